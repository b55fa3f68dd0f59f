"""SALib reads what `talus study --export-salib` writes and finds talus's indices.

Run by .ci/run in a virtual environment with SALib and pytest (tests/python/requirements.txt);
TALUS_BIN names the talus binary. Each case runs a study into a temporary folder, then SALib's
analyser on salib/problem.json, X.txt and Y.txt, and compares the point estimates with talus's
CSV. The estimators are the same formulas (Saltelli 2010 S1, Jansen ST, Saltelli 2002 S2 on
outputs normalised by their mean and standard deviation; Morris mu* as SALib scales it), so the
numbers agree to rounding; the confidence intervals are computed differently and not compared.
"""
import csv
import json
import os
import pathlib
import subprocess

import numpy as np
import pytest
from SALib.analyze import morris, sobol

REPO = pathlib.Path(__file__).resolve().parents[2]
TALUS = os.environ.get("TALUS_BIN", str(REPO / "target" / "release" / "talus"))


def study_file(tmp, method, extra, parameters):
    base = (REPO / "experiments" / "study_base.toml").read_text()
    base = base.replace('"../atlas_geometry/', f'"{REPO}/atlas_geometry/')
    (tmp / "study_base.toml").write_text(base)
    text = f"""name = "salib_{method}"
experiment = "study_base.toml"
method = "{method}"
seed = 11
bootstrap = 20
outputs = ["sim2.dorsiflexion_deg", "sim2.peak_force_n.PTT"]
{extra}
{parameters}
"""
    path = tmp / f"{method}.toml"
    path.write_text(text)
    return path


PARAMETERS = """
[[parameter]]
pattern = "PTT.t*.x"
scale = 1.0

[[parameter]]
pattern = "PTT.tcs.y"
scale = 0.5

[[parameter]]
pattern = "*.E"
scale = 3.0
"""

GROUPED = PARAMETERS.replace('pattern = "*.E"\nscale = 3.0', 'pattern = "*.E"\nscale = 3.0\ngroup = "cartilage"')


def run(tmp, path):
    out = tmp / "out"
    subprocess.run([TALUS, "study", str(path), "--out", str(out), "--export-salib"], check=True, capture_output=True)
    salib = out / "salib"
    problem = json.loads((salib / "problem.json").read_text())
    X = np.loadtxt(salib / "X.txt", ndmin=2)
    Y = np.loadtxt(salib / "Y.txt", ndmin=2)
    with open(out / ("sobol.csv" if (out / "sobol.csv").exists() else "morris.csv")) as f:
        table = list(csv.DictReader(f))
    pairs = []
    if (out / "sobol_s2.csv").exists():
        with open(out / "sobol_s2.csv") as f:
            pairs = list(csv.DictReader(f))
    outputs = ["sim2.dorsiflexion_deg", "sim2.peak_force_n.PTT"]
    return problem, X, Y, table, pairs, outputs


def names(problem):
    groups = problem.get("groups")
    return list(dict.fromkeys(groups)) if groups else problem["names"]


def sobol_equals_salibs(problem, y, table, output, second_order):
    """talus's S1 and ST of `output` (rows of sobol.csv) are SALib's on the same outputs `y`;
    returns SALib's analysis."""
    si = sobol.analyze(problem, y, calc_second_order=second_order, num_resamples=10, seed=1)
    rows = {r["factor"]: r for r in table if r["output"] == output}
    assert list(rows) == names(problem)
    for i, f in enumerate(names(problem)):
        assert float(rows[f]["S1"]) == pytest.approx(si["S1"][i], abs=1e-12, rel=1e-10)
        assert float(rows[f]["ST"]) == pytest.approx(si["ST"][i], abs=1e-12, rel=1e-10)
    return si


@pytest.mark.parametrize("second_order", [False, True])
@pytest.mark.parametrize("parameters", [PARAMETERS, GROUPED], ids=["ungrouped", "grouped"])
def test_sobol_indices_equal_salibs(tmp_path, second_order, parameters):
    extra = f"samples = 64\nsecond_order = {'true' if second_order else 'false'}"
    problem, X, Y, table, pairs, outputs = run(tmp_path, study_file(tmp_path, "sobol", extra, parameters))
    factors = names(problem)
    assert Y.shape[0] == X.shape[0] == 64 * ((2 if second_order else 1) * len(factors) + 2)
    for j, output in enumerate(outputs):
        si = sobol_equals_salibs(problem, Y[:, j], table, output, second_order)
        if second_order:
            got = {(r["factor_1"], r["factor_2"]): float(r["S2"]) for r in pairs if r["output"] == output}
            assert len(got) == len(factors) * (len(factors) - 1) // 2
            for a in range(len(factors)):
                for b in range(a + 1, len(factors)):
                    assert got[(factors[a], factors[b])] == pytest.approx(si["S2"][a, b], abs=1e-12, rel=1e-10)


@pytest.mark.parametrize("parameters", [PARAMETERS, GROUPED], ids=["ungrouped", "grouped"])
def test_morris_measures_equal_salibs(tmp_path, parameters):
    problem, X, Y, table, _, outputs = run(tmp_path, study_file(tmp_path, "morris", "samples = 12\nlevels = 4", parameters))
    factors = names(problem)
    for j, output in enumerate(outputs):
        si = morris.analyze(problem, X, Y[:, j], num_levels=4, num_resamples=10, seed=1)
        rows = {r["factor"]: r for r in table if r["output"] == output}
        assert list(rows) == factors
        for i, f in enumerate(factors):
            assert float(rows[f]["mu_star_range"]) == pytest.approx(si["mu_star"][i], abs=1e-12, rel=1e-10)
            if f == "cartilage":  # a group has no sign: talus gives NaN for mu, SALib a mean of signs
                assert np.isnan(float(rows[f]["sigma_range"])) and np.isnan(si["sigma"][i])
                continue
            assert float(rows[f]["mu_range"]) == pytest.approx(si["mu"][i], abs=1e-12, rel=1e-10)
            assert float(rows[f]["sigma_range"]) == pytest.approx(si["sigma"][i], abs=1e-12, rel=1e-10)


def test_a_design_made_by_salib_runs_in_talus(tmp_path):
    """SALib's own Saltelli sample, given with --samples-from, gives the indices SALib finds."""
    from SALib.sample import sobol as sobol_sample

    path = study_file(tmp_path, "sobol", "samples = 32", PARAMETERS)
    problem = {"num_vars": 5, "names": ["PTT.tfs.x", "PTT.tcs.x", "PTT.tcs.y", "medial.E", "lateral.E"],
               "bounds": [[-1, 1], [-1, 1], [-0.5, 0.5], [-3, 3], [-3, 3]]}
    X = sobol_sample.sample(problem, 32, calc_second_order=False, seed=5)
    np.savetxt(tmp_path / "X.txt", X)
    out = tmp_path / "given"
    subprocess.run([TALUS, "study", str(path), "--out", str(out), "--samples-from", str(tmp_path / "X.txt"),
                    "--export-salib"], check=True, capture_output=True)
    Y = np.loadtxt(out / "salib" / "Y.txt", ndmin=2)
    assert np.array_equal(np.loadtxt(out / "salib" / "X.txt", ndmin=2), X), "talus ran SALib's rows as given"
    with open(out / "sobol.csv") as f:
        table = [r for r in csv.DictReader(f) if r["output"] == "sim2.dorsiflexion_deg"]
    si = sobol.analyze(problem, Y[:, 0], calc_second_order=False, num_resamples=10, seed=1)
    assert [float(r["S1"]) for r in table] == pytest.approx(list(si["S1"]), abs=1e-12, rel=1e-10)
    assert [float(r["ST"]) for r in table] == pytest.approx(list(si["ST"]), abs=1e-12, rel=1e-10)


def test_spatial_sobol_indices_equal_salibs(tmp_path):
    """A Sobol study of a spatial output (inversion laxity after ATF is cut, 6 DOF), as bundled
    in experiments/spatial_sobol.toml with fewer samples: SALib finds talus's indices."""
    text = (REPO / "experiments" / "spatial_sobol.toml").read_text()
    text = text.replace('experiment = "sprain.toml"', f'experiment = "{REPO}/experiments/sprain.toml"')
    text = text.replace("samples = 256", "samples = 32").replace("bootstrap = 200", "bootstrap = 20")
    path = tmp_path / "spatial_sobol.toml"
    path.write_text(text)
    out = tmp_path / "out"
    subprocess.run([TALUS, "study", str(path), "--out", str(out), "--export-salib"], check=True, capture_output=True)
    problem = json.loads((out / "salib" / "problem.json").read_text())
    Y = np.loadtxt(out / "salib" / "Y.txt", ndmin=2)
    with open(out / "sobol.csv") as f:
        table = list(csv.DictReader(f))
    factors = names(problem)
    assert len(factors) == 6 and Y.shape[0] == 32 * 8
    for j, output in enumerate(["spatial.inversion_pf0_ATF.inversion_deg_at.5", "spatial.inversion_pf0_ATF.force_n_at.5.CF"]):
        sobol_equals_salibs(problem, Y[:, j], table, output, False)
