"""The talus binary the tests compare against: TALUS_BIN, or the repository's release build,
brought up to date first (a no-op when it is; CI sets TALUS_BIN to the one `cargo test
--release` built)."""

import os
import subprocess
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]

if "TALUS_BIN" not in os.environ:
    subprocess.run(["cargo", "build", "--release", "--quiet", "--bin", "talus"], cwd=REPO, check=True)
    os.environ["TALUS_BIN"] = str(REPO / "target" / "release" / "talus")
