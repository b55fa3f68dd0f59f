"""The one abi3 wheel on another CPython than the test venv's (CI runs it on 3.9, the floor):
it imports, calibrates, sweeps and runs the paper's experiment, and its sweep is the CLI's CSV
number for number (bit for bit, as the full tests check on 3.11).

    python tests/python/abi3_check.py TALUS_BIN
"""

import csv
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

import talus

REPO = Path(__file__).resolve().parents[2]


def main(binary: str) -> None:
    atlas_path = REPO / "atlas_geometry" / "borucka2019-map.toml"
    with tempfile.TemporaryDirectory() as tmp:
        fitted = Path(tmp) / "fitted.json"
        table = Path(tmp) / "sweep.csv"
        subprocess.run([binary, "calibrate", str(atlas_path), "--out", str(fitted)], check=True, capture_output=True)
        subprocess.run([binary, "sweep", str(fitted), "--from", "-5", "--to", "5", "--steps", "51", "--out", str(table)],
                       check=True, capture_output=True)
        with open(table, newline="") as f:
            rows = list(csv.DictReader(f))
    frame = talus.sweep(talus.Atlas.from_toml(atlas_path).calibrate(), talus.steps(-5, 5, 51))
    for column in ("m_ext_nm", "theta_deg", "px_mm", "py_mm", "contact_force_n"):
        cli = np.array([float(r[column]) for r in rows])
        assert np.array_equal(cli, frame[column].to_numpy()), column
    run = talus.run_experiment(REPO / "experiments" / "paper.toml")
    assert run.failures == [], run.failures
    print(f"talus {talus.__version__} on CPython {sys.version.split()[0]}: the sweep is the CLI's, "
          f"sim2 range {run.summary.loc['sim2', 'total_range_deg']:.4f} deg")


if __name__ == "__main__":
    main(sys.argv[1])
