"""A fresh folder where a page's code blocks or a notebook run as a user's would: the
repository's input folders linked, `talus` the binary under test, `python` this interpreter, and
`sbatch` a stand-in that runs an array job's tasks one after another, as Slurm would."""

from __future__ import annotations

import os
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
LINKED = ["atlas_geometry", "data", "examples", "experiments", "tests"]

SBATCH = """#!/usr/bin/env bash
set -euo pipefail
array=${1#--array=}
shift
first=${array%-*}; last=${array#*-}
for ((k = first; k <= last; k++)); do
  SLURM_ARRAY_TASK_ID=$k SLURM_ARRAY_TASK_COUNT=$((last - first + 1)) bash "$@"
done
"""


def workspace(tmp_path: Path) -> tuple[Path, dict[str, str]]:
    """The folder to run in, and the environment to run with."""
    work = tmp_path / "work"
    work.mkdir()
    for name in LINKED:
        (work / name).symlink_to(REPO / name)
    tools = tmp_path / "bin"
    tools.mkdir()
    (tools / "talus").symlink_to(os.environ["TALUS_BIN"])
    (tools / "python").symlink_to(sys.executable)
    (tools / "sbatch").write_text(SBATCH)
    (tools / "sbatch").chmod(0o755)
    env = dict(os.environ, PATH=f"{tools}{os.pathsep}{os.environ['PATH']}", MPLBACKEND="Agg")
    return work, env
