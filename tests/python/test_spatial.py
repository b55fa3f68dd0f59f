"""The spatial statics from Python: talus.spatial_sweep equals the CLI's spatial/NAME.csv value
for value, for a free sweep, a sectioned one at a prescribed plantarflexion and a force sweep
(the anterior drawer, 6 DOF and planar); talus.sweep's force sweep equals the CLI's; unstable
equilibria warn; bad input raises the documented exception naming the keyword and value."""

import os
import subprocess
import tomllib
from pathlib import Path

import warnings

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
    for name in ("spatial", "sprain", "drawer"):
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
    expect(talus.InvalidValueError, lambda: talus.spatial_sweep(ATLAS, [0.0, float("nan")]), field="loads[1]")
    expect(talus.InvalidValueError, lambda: talus.spatial_sweep(ATLAS, loads, axis="inversion", dof="planar"), field="axis")
    expect(talus.InvalidValueError, lambda: talus.spatial_sweep(ATLAS, loads, direction=[0, 0, 0], load="force"), field="direction")
    with pytest.raises(TypeError, match="`cut` = 'ATF': expected a list of strings"):
        talus.spatial_sweep(ATLAS, loads, cut="ATF")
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


def test_a_force_sweep_equals_the_clis_csv_in_both_models(runs):
    """experiments/drawer.toml: 0 .. 150 N toward anterior at the contacts' centroid."""
    forces = talus.steps(0, 150, 31)
    held = talus.spatial_sweep(ATLAS, forces, axis="anterior-drawer", plantarflexion_deg=0.0, cut=["ATF"])
    csv_equals_frame(runs / "drawer" / "spatial" / "drawer_pf0_ATF.csv", held)
    assert held.columns[0] == "prescribed_n" and held["accepted"].all()
    planar = talus.spatial_sweep(ATLAS, forces, axis="anterior-drawer", dof="planar")
    csv_equals_frame(runs / "drawer" / "spatial" / "drawer_sagittal_intact.csv", planar)
    assert (planar[["inversion_deg", "internal_rotation_deg", "tz_mm"]] == 0.0).all().all()
    # The calibrated planar model under the same force: the run's own calibration.
    calibration = talus.Calibration.from_json(runs / "drawer" / "fitted.json")
    frame = talus.sweep(calibration, forces, axis="anterior-drawer")
    csv_equals_frame(runs / "drawer" / "drawer_planar_model.csv", frame)
    assert (frame["fx_n"] == forces).all() and (frame["fy_n"] == 0.0).all()
    # The anterior force draws the TCS forward in all three.
    for table in (held, planar, frame):
        column = "tx_mm" if "tx_mm" in table.columns else "px_mm"
        assert table[column].iloc[-1] > table[column].iloc[0], column


def test_unstable_equilibria_warn_and_stable_ones_do_not():
    inversion = talus.steps(-5, 5, 21)
    with pytest.warns(talus.UnstableEquilibriumWarning, match=r"accepted equilibria are unstable \(prescribed_nm = 4.5, 5.0\)"):
        frame = talus.spatial_sweep(ATLAS, inversion, axis="inversion", cut=["ATF"])
    assert frame["unstable"].tolist() == [False] * 19 + [True, True]
    with pytest.warns(talus.UnstableEquilibriumWarning, match="spatial.inversion_ATF"):
        talus.run_experiment(REPO / "tests" / "data" / "unstable_inversion.toml")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        talus.spatial_sweep(ATLAS, inversion, axis="inversion")


def test_output_families_are_the_clis_list():
    families = talus.output_families()
    listed = subprocess.run([TALUS, "study", "--list-outputs"], check=True, capture_output=True, text=True).stdout
    for row in families.itertuples():
        assert f"{row.grammar} " in listed and row.meaning in listed, row.grammar
    spatial = families[families["sweeps"].str.contains("spatial")]
    assert {"spatial.CASE.inversion_deg_at.X", "SWEEP.force_n_at.X.LIG"} <= set(spatial["grammar"])
