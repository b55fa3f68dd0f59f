"""The Python reference (docs/python_reference.py) has a page for every public function and
class, each with its signature and a docstring (the generator refuses a name without one)."""

import inspect
import runpy

import talus
from workspace import REPO


def test_every_public_name_has_its_page(tmp_path):
    reference = runpy.run_path(str(REPO / "docs" / "python_reference.py"))
    written = {p.stem for p in reference["write"](tmp_path)}
    public = {n for n in talus.__all__ if inspect.isclass(getattr(talus, n)) or inspect.isfunction(getattr(talus, n))}
    assert written == public
    for name in ("sweep", "Study", "Experiment", "run_experiment"):
        text = (tmp_path / f"{name}.md").read_text()
        assert text.startswith(f"# talus.{name}") and f"talus.{name}(" in text, text[:200]
    assert "from_toml" in (tmp_path / "Experiment.md").read_text()  # a class's inherited methods too
    index = (tmp_path / "README.md").read_text()
    assert all(f"]({n}.md)" in index for n in public)
