"""Every code block of README.md and docs/ runs as pasted, so that no snippet rots.

A fenced block's info string names its language, then flags:

- ``sh``: run by bash (``set -euo pipefail``) in a fresh folder per page, where the repository's
  input folders (atlas_geometry, data, examples, experiments, tests) are linked and ``talus`` is
  the binary under test, so that what a block writes lands there, never in the repository. The
  blocks of a page run in order in that folder (a later block reads what an earlier one wrote).
  ``sbatch`` is a stand-in that runs an array job's tasks one after another, as Slurm would.
- ``sh ci``: a command CI runs itself (building, testing, installing): each of its lines must be
  in .ci/run, so that the README cannot name a command CI does not run.
- ``python``: run in that folder by this interpreter (the installed package), the page's blocks
  in one namespace in order, as a notebook runs its cells.
- ``text output``: what the block before it prints; each line must appear in its output in
  order (a line ``...`` stands for any lines, a line ending in ``...`` for any line it begins).
- ``toml``, ``csv``: files shown; each must parse.
- ``rust``: compiled and run by ``cargo test`` as doc tests (src/lib.rs includes the pages).
- ``text``: a layout or a listing; nothing to run.

A block without a language would be a Rust doc test by rustdoc's rule, and is refused here.
"""

from __future__ import annotations

import csv
import io
import json
import os
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest
from workspace import REPO, workspace

try:
    import tomllib
except ModuleNotFoundError:  # CPython 3.9, 3.10
    tomllib = None

PAGES = [REPO / "README.md", *sorted((REPO / "docs").rglob("*.md"))]
LANGUAGES = {"sh", "python", "text", "toml", "csv", "rust"}
README_MAX_LINES = 300

FENCE = re.compile(r"^(\s*)```(.*)$")


@dataclass
class Block:
    page: Path
    line: int
    language: str
    flags: list[str]
    code: str
    printed: str | None = None

    def where(self) -> str:
        return f"{self.page.relative_to(REPO)}:{self.line}"


def blocks(page: Path) -> list[Block]:
    found, lines, i = [], page.read_text().splitlines(), 0
    while i < len(lines):
        m = FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        indent, info = len(m.group(1)), m.group(2).split()
        start, body = i + 1, []
        i += 1
        while i < len(lines) and not FENCE.match(lines[i]):
            body.append(lines[i][indent:] if lines[i][:indent].strip() == "" else lines[i])
            i += 1
        if i == len(lines):
            raise AssertionError(f"{page.relative_to(REPO)}:{start}: a code block is never closed")
        i += 1
        found.append(Block(page, start, info[0] if info else "", info[1:], "\n".join(body) + "\n"))
    return found


def page_id(page: Path) -> str:
    return str(page.relative_to(REPO))


def matches(line: str, want: str) -> bool:
    return line.startswith(want[:-3]) if want.endswith("...") else line == want


def expect(block: Block, expected: Block, printed: str) -> None:
    """Each expected line appears in the output, in order; `...` skips any lines, and a line
    ending in `...` matches any line it begins."""
    out = [line.rstrip() for line in printed.splitlines()]
    at, skipping = 0, False
    for want in (line.rstrip() for line in expected.code.splitlines()):
        if want == "...":
            skipping = True
            continue
        while at < len(out) and not matches(out[at], want):
            if not skipping:
                raise AssertionError(f"{expected.where()}: expected {want!r}, {block.where()} printed {out[at]!r}\n{printed}")
            at += 1
        if at == len(out):
            raise AssertionError(f"{expected.where()}: {want!r} is not in what {block.where()} printed\n{printed}")
        at += 1
        skipping = False


RUNNER = """
import json, sys, traceback
namespace = {"__name__": "__main__"}
for where, code in json.load(sys.stdin):
    print(f"\\x00{where}", flush=True)
    try:
        exec(compile(code, where, "exec"), namespace)
    except BaseException:
        traceback.print_exc()
        sys.exit(f"the block at {where} failed")
    sys.stdout.flush()
"""


def run_python(group: list[Block], work: Path, env: dict[str, str]) -> dict[str, str]:
    """The page's Python blocks in one interpreter and one namespace; each block's output."""
    payload = json.dumps([(b.where(), b.code) for b in group])
    done = subprocess.run([sys.executable, "-c", RUNNER], input=payload, capture_output=True, text=True,
                          cwd=work, env=env, timeout=900)
    assert done.returncode == 0, f"{done.stdout}\n{done.stderr}"
    printed, current = {}, None
    for line in done.stdout.splitlines(keepends=True):
        if line.startswith("\x00"):
            current = line[1:].strip()
            printed[current] = ""
        elif current is not None:
            printed[current] += line
    return printed


@pytest.mark.parametrize("page", PAGES, ids=page_id)
def test_every_block_runs_as_pasted(page: Path, tmp_path: Path) -> None:
    found = blocks(page)
    work, env = workspace(tmp_path)
    ci = (REPO / ".ci" / "run").read_text()
    lib = (REPO / "src" / "lib.rs").read_text()
    python = [b for b in found if b.language == "python"]
    printed_py = run_python(python, work, env) if python else {}
    previous = None
    for block in found:
        assert block.language in LANGUAGES, f"{block.where()}: a code block needs one of {sorted(LANGUAGES)}"
        if block.language == "sh" and "ci" in block.flags:
            for line in block.code.splitlines():
                assert line.strip() in ci, f"{block.where()}: CI (.ci/run) does not run {line!r}"
        elif block.language == "sh":
            done = subprocess.run(["bash", "-c", "set -euo pipefail\n" + block.code], capture_output=True,
                                  text=True, cwd=work, env=env, timeout=900)
            assert done.returncode == 0, f"{block.where()} exited {done.returncode}\n{done.stdout}\n{done.stderr}"
            block.printed = done.stdout + done.stderr
        elif block.language == "python":
            block.printed = printed_py[block.where()]
        elif block.language == "text" and "output" in block.flags:
            assert previous is not None and previous.printed is not None, f"{block.where()}: output of no block that runs"
            expect(previous, block, previous.printed)
        elif block.language == "rust":
            included = f'include_str!("../{page.relative_to(REPO)}")'
            assert included in lib, f"{block.where()}: src/lib.rs's guide module must include {page_id(page)}"
        elif block.language == "toml" and tomllib is not None:
            tomllib.loads(block.code)
        elif block.language == "csv":
            rows = list(csv.reader(io.StringIO(block.code)))
            assert len({len(r) for r in rows}) == 1, f"{block.where()}: rows of different lengths"
        previous = block


def test_readme_is_a_quickstart() -> None:
    lines = (REPO / "README.md").read_text().splitlines()
    assert len(lines) <= README_MAX_LINES, f"README.md has {len(lines)} lines; the reference goes under docs/"


def test_every_page_is_reachable_from_the_readme() -> None:
    """Each page of docs/ is linked from README.md or from a page it links, so a reader finds it."""
    seen, todo = set(), [REPO / "README.md"]
    while todo:
        page = todo.pop()
        if page in seen:
            continue
        seen.add(page)
        for target in re.findall(r"\]\(([^)#\s]+\.md)(?:#[^)]*)?\)", page.read_text()):
            linked = (page.parent / target).resolve()
            assert linked.is_file(), f"{page_id(page)} links {target}, which does not exist"
            todo.append(linked)
    missing = [page_id(p) for p in PAGES if p.resolve() not in seen]
    assert not missing, f"pages no link reaches: {missing}"


def test_the_trade_off_table_of_the_guide_is_the_committed_front() -> None:
    """docs/identify.md quotes results/tradeoff/tradeoff.csv row for row, as the CSV rounds."""
    rows = list(csv.DictReader((REPO / "results" / "tradeoff" / "tradeoff.csv").open()))
    quoted = [line for line in (REPO / "docs" / "identify.md").read_text().splitlines()
              if line.startswith(("| weight", "| **weight", "| borucka"))]
    yes = {"true": "yes", "false": "no"}

    def cell(row: dict) -> str:
        label = f"**{row['label']}**" if row["chosen"] == "true" else row["label"]
        return (f"| {label} | {yes[row['converged']]} | {row['headline_within_5pct']} of 12 | "
                f"{100 * float(row['rms_relative']):.2f} % | {100 * float(row['targets_rms_relative']):.2f} % | "
                f"{float(row['worst_abs_z']):.2f} | {yes[row['signs_as_in_vivo']]} | "
                f"{'yes' if row['pareto'] == 'true' else ''} |")

    assert [q.replace("  |", " |") for q in quoted] == [cell(r).replace("  |", " |") for r in rows]
