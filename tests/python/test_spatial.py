"""The spatial statics from Python: talus.spatial_sweep equals the CLI's spatial/NAME.csv value
for value, for a free sweep and for a sectioned one at a prescribed plantarflexion; bad input
raises the documented exception naming the keyword and value."""

import os
import subprocess
import tomllib
from pathlib import Path

import numpy as np
import pytest

import talus
from test_package import csv_equals_frame, expect

REPO = Path(__file__).resolve().parents[2]
TALUS = os.environ["TALUS_BIN"]
# The atlas the two experiments name (read off spatial.toml, so that promoting another breaks nothing).
ATLAS = (REPO / "experiments" / tomllib.loads((REPO / "experiments" / "spatial.toml").read_text())["atlas"]).resolve()


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    out = tmp_path_factory.mktemp("spatial")
    for name in ("spatial", "sprain"):
        subprocess.run([TALUS, "run", f"experiments/{name}.toml", "--no-figures", "--out", out / name], check=True, cwd=REPO, capture_output=True)
    return out


def test_a_free_spatial_sweep_equals_the_clis_csv(runs):
    for axis, name in (("plantarflexion", "sagittal"), ("inversion", "inversion"), ("internal-rotation", "rotation")):
        frame = talus.spatial_sweep(ATLAS, talus.steps(-5, 5, 51), axis=axis)
        assert frame["accepted"].all()
        csv_equals_frame(runs / "spatial" / "spatial" / f"{name}.csv", frame)


def test_a_sectioned_sweep_at_a_prescribed_angle_equals_the_clis_csv(runs):
    atlas = talus.Atlas.from_toml(ATLAS)
    frame = talus.spatial_sweep(atlas, talus.steps(-5, 5, 41), axis="inversion", plantarflexion_deg=10.0, cut=["ATF", "CF"])
    csv_equals_frame(runs / "sprain" / "spatial" / "inversion_pf10_ATF-CF.csv", frame)
    assert "force_ATF_n" not in frame.columns and (frame["plantarflexion_deg"] == 10.0).all()


def test_bad_spatial_input_names_the_keyword():
    loads = np.array([0.0, 1.0])
    expect(talus.InvalidValueError, lambda: talus.spatial_sweep(ATLAS, loads, axis="sideways"), field="axis", value="sideways")
    expect(talus.InvalidValueError, lambda: talus.spatial_sweep(ATLAS, loads, cut=["ACL"]), field="cut[0]", value="ACL")
    expect(talus.InvalidValueError, lambda: talus.spatial_sweep(ATLAS, loads, plantarflexion_deg=90.0), field="plantarflexion_deg")
    expect(talus.InvalidValueError, lambda: talus.spatial_sweep(ATLAS, [0.0, float("nan")]), field="moments[1]")
    expect(talus.InvalidValueError, lambda: talus.spatial_sweep(ATLAS, loads, cut="ATF"), field="cut")
    expect(talus.InvalidValueError, lambda: talus.spatial_sweep(ATLAS, loads, axial_n=-5.0), field="axial_n")


def test_run_experiment_returns_the_spatial_sweeps(runs, tmp_path):
    run = talus.run_experiment(REPO / "experiments" / "sprain.toml")
    assert run.failures == [] and run.sweeps == {} and len(run.summary) == 0
    assert sorted(run.spatial) == sorted(c["name"] for c in run.spatial_raw["cases"])
    for name, frame in run.spatial.items():
        csv_equals_frame(runs / "sprain" / "spatial" / f"{name}.csv", frame)
    # With a folder, the same tables and the files of `talus run`.
    written = talus.run_experiment(REPO / "experiments" / "spatial.toml", tmp_path / "out", figures=False)
    assert (tmp_path / "out" / "spatial" / "summary.json").exists()
    csv_equals_frame(runs / "spatial" / "spatial" / "inversion.csv", written.spatial["inversion"])
    assert written.spatial_raw["reduction"][0]["planar"] == "sim2"
