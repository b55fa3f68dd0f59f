"""Writes the Python package's reference from its docstrings: a Markdown page per public
function and class of ``talus.__all__`` (its signature, its docstring, and a class's public
methods and properties), and an index. CI writes it to target/python-reference/.

    python docs/python_reference.py OUT_DIR
"""

from __future__ import annotations

import inspect
import sys
from pathlib import Path

import talus


def _doc(obj: object) -> str:
    doc = inspect.getdoc(obj)
    if not doc:
        raise SystemExit(f"talus.{getattr(obj, '__qualname__', obj)} has no docstring")
    return doc


def _signature(name: str, obj: object) -> str:
    try:
        return f"{name}{inspect.signature(obj)}"  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return name


def page(name: str, obj: object) -> str:
    """One name's page."""
    kind = "class" if inspect.isclass(obj) else "function"
    lines = [f"# talus.{name}", "", f"*{kind}*", "", "```python", _signature(f"talus.{name}", obj), "```", "", _doc(obj), ""]
    if inspect.isclass(obj):
        members = {n: m for base in reversed(obj.__mro__[:-1]) for n, m in vars(base).items()}
        for n, m in sorted(members.items()):
            if n.startswith("_") and n != "__getitem__":
                continue
            target = m.__func__ if isinstance(m, (classmethod, staticmethod)) else m
            if isinstance(m, property):
                lines += [f"## {name}.{n}", "", "*property*", "", _doc(m), ""]
            elif inspect.isfunction(target):
                lines += [f"## {name}.{n}", "", "```python", _signature(f"{name}.{n}", target), "```", "", _doc(target), ""]
    return "\n".join(lines)


def write(out: Path) -> list[Path]:
    """Every page and the index, into ``out``; the paths written."""
    out.mkdir(parents=True, exist_ok=True)
    written, index = [], ["# talus (Python): reference", "", "Generated from the docstrings by docs/python_reference.py.", ""]
    for name in sorted(talus.__all__):
        obj = getattr(talus, name)
        if not (inspect.isclass(obj) or inspect.isfunction(obj)):
            continue
        path = out / f"{name}.md"
        path.write_text(page(name, obj))
        written.append(path)
        summary = _doc(obj).split("\n\n")[0].replace("\n", " ")
        index.append(f"- [{name}]({name}.md): {summary}")
    (out / "README.md").write_text("\n".join(index) + "\n")
    return written


if __name__ == "__main__":
    if len(sys.argv) != 2:
        raise SystemExit("usage: python docs/python_reference.py OUT_DIR")
    pages = write(Path(sys.argv[1]))
    print(f"wrote {len(pages)} pages and README.md to {sys.argv[1]}")
