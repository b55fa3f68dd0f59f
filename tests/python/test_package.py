"""The Python package (python/, `pip install ./python`) against the CLI and SciPy.

- calibrate: every bundled atlas, and a seeded campaign of perturbed ones, writes the very bytes
  `talus calibrate` writes (fitted.json and its two tables), and its DataFrames hold the CSV's
  numbers bit for bit;
- sweep: moment and angle sweeps equal `talus sweep`'s CSV value for value (NaN where it has
  NaN), from a Calibration and from the CLI's fitted.json;
- run_experiment and study write what `talus run` and `talus study` write;
- fit_law agrees with scipy.optimize.curve_fit on seeded noisy data (unweighted, weighted,
  absolute sigma) to 1e-8 relative in the parameters and standard errors;
- bad input raises the documented exception, naming the file, field and value;
- Ctrl-C stops a study, keeping its samples for a resume; the GIL is released meanwhile.
"""

import json
import math
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy.optimize import curve_fit

import talus

REPO = Path(__file__).resolve().parents[2]
TALUS = os.environ["TALUS_BIN"]
ATLASES = sorted((REPO / "atlas_geometry").glob("*.toml"))


def cli(*args, check=True):
    return subprocess.run([TALUS, *map(str, args)], capture_output=True, text=True, check=check, cwd=REPO)


def csv_equals_frame(csv_path: Path, frame: pd.DataFrame):
    """Every cell of the CLI's CSV equals the frame's: numbers bit for bit (NaN where NaN),
    booleans, counts (empty where absent) and text."""
    text = pd.read_csv(csv_path, dtype=str, keep_default_na=False)
    frame = frame.reset_index() if frame.index.name else frame
    assert list(text.columns) == list(frame.columns), csv_path
    assert len(text) == len(frame), csv_path
    for name in text.columns:
        for i, (cell, value) in enumerate(zip(text[name], frame[name])):
            where = f"{csv_path.name}: row {i}, column {name}: CLI {cell!r}, Python {value!r}"
            if cell in ("true", "false"):
                assert value is not pd.NA and bool(value) == (cell == "true"), where
            elif cell == "" or cell == "NaN":
                missing = value is pd.NA or value is None or value == "" or (isinstance(value, float) and math.isnan(value))
                assert missing, where
            elif isinstance(value, (float, np.floating)):
                assert float(cell) == value or (math.isnan(float(cell)) and math.isnan(value)), where
                assert np.float64(float(cell)).tobytes() == np.float64(value).tobytes(), where
            elif isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_)):
                assert int(cell) == value, where
            else:
                assert str(value) == cell, where


def perturbed_atlases(count, seed=18):
    """Seeded perturbations of the literature atlas: every attachment coordinate N(0, 1 mm)."""
    rng = np.random.default_rng(seed)
    base = talus.Atlas.from_toml(REPO / "atlas_geometry" / "borucka2019.toml")
    paths = [p for p in base.parameters if ".tfs." in p or ".tcs." in p]
    for _ in range(count):
        yield base.shifted(dict(zip(paths, rng.normal(0.0, 1.0, len(paths)))))


@pytest.mark.parametrize("atlas_path", ATLASES, ids=lambda p: p.stem)
def test_calibrate_writes_the_clis_bytes(atlas_path, tmp_path):
    (tmp_path / "cli").mkdir()
    cli("calibrate", atlas_path, "--out", tmp_path / "cli" / "fitted.json")
    calibration = talus.Atlas.from_toml(atlas_path).calibrate()
    (tmp_path / "py").mkdir()
    calibration.to_json(tmp_path / "py" / "fitted.json")
    for name in ["fitted.json", "fitted.csv", "fitted_targets.csv", "fitted.csv.json", "fitted_targets.csv.json"]:
        assert (tmp_path / "py" / name).read_bytes() == (tmp_path / "cli" / name).read_bytes(), name
    csv_equals_frame(tmp_path / "cli" / "fitted.csv", calibration.params)
    csv_equals_frame(tmp_path / "cli" / "fitted_targets.csv", calibration.targets)
    assert calibration.to_dict() == json.loads((tmp_path / "cli" / "fitted.json").read_text())


def test_calibrate_matches_the_cli_on_a_campaign_of_perturbed_atlases(tmp_path):
    usable = 0
    for k, atlas in enumerate(perturbed_atlases(40)):
        path = tmp_path / f"atlas{k}.toml"
        path.write_text(atlas.to_toml())
        run = cli("calibrate", path, "--out", tmp_path / f"cli{k}.json", check=False)
        calibration = talus.Atlas.from_toml(path).calibrate()
        csv_equals_frame(tmp_path / f"cli{k}.csv", calibration.params)
        if run.returncode == 0:
            usable += 1
            assert calibration.usable
            assert calibration.to_dict() == json.loads((tmp_path / f"cli{k}.json").read_text())
        else:
            assert not calibration.usable and calibration.unusable_reason
            with pytest.raises(talus.TalusError):
                calibration.to_json(tmp_path / f"py{k}.json")
    assert usable >= 30, usable


@pytest.mark.parametrize("atlas_path", ATLASES, ids=lambda p: p.stem)
def test_sweep_equals_the_clis_csv(atlas_path, tmp_path):
    fitted = tmp_path / "fitted.json"
    cli("calibrate", atlas_path, "--out", fitted)
    cli("sweep", fitted, "--from", -5, "--to", 5, "--steps", 51, "--out", tmp_path / "moment.csv", check=False)
    cli("sweep", fitted, "--angle", "--from", -30, "--to", 40, "--steps", 36, "--out", tmp_path / "angle.csv", check=False)
    calibration = talus.Atlas.from_toml(atlas_path).calibrate()
    for source in (calibration, fitted, talus.Calibration.from_json(fitted)):
        csv_equals_frame(tmp_path / "moment.csv", talus.sweep(source, talus.steps(-5, 5, 51)))
        csv_equals_frame(tmp_path / "angle.csv", talus.sweep(source, angles=talus.steps(-30, 40, 36)))
    # Loads in any order, any container: the same rows in the order given.
    loads = talus.steps(-5, 5, 51)
    shuffled = np.random.default_rng(3).permutation(51)
    table = talus.sweep(calibration, list(loads[shuffled]))
    reference = talus.sweep(calibration, loads)
    pd.testing.assert_frame_equal(table, reference.iloc[shuffled].reset_index(drop=True))
    # A strided (non-contiguous) array is copied once and gives the same rows.
    strided = np.repeat(loads, 2)[::2]
    pd.testing.assert_frame_equal(talus.sweep(calibration, strided), reference)


def test_steps_are_the_clis_loads_and_linspace_the_same_numbers_here():
    assert list(talus.steps(-5, 5, 51)) == [round(-5 + 0.2 * k, 10) for k in range(51)]
    assert np.array_equal(talus.steps(-0.2, 0.2, 51), np.round(np.linspace(-0.2, 0.2, 51), 12))


def test_run_experiment_writes_what_talus_run_writes(tmp_path, monkeypatch):
    monkeypatch.chdir(REPO)  # summary.json names the experiment as given
    cli("run", "experiments/paper.toml", "--out", tmp_path / "cli", "--no-figures")
    talus.run_experiment("experiments/paper.toml", tmp_path / "py", figures=False)
    names = sorted(p.name for p in (tmp_path / "cli").iterdir())
    assert names == sorted(p.name for p in (tmp_path / "py").iterdir())
    for name in names:
        if name != "manifest.json":  # its command line and times differ
            assert (tmp_path / "py" / name).read_bytes() == (tmp_path / "cli" / name).read_bytes(), name
    memory = talus.run_experiment("experiments/paper.toml")
    assert memory.out is None and memory.failures == []
    for sim, table in memory.sweeps.items():
        csv_equals_frame(tmp_path / "cli" / f"{sim}.csv", table)
    csv_equals_frame(tmp_path / "cli" / "fitted.csv", memory.fits["base"])
    summary = json.loads((tmp_path / "cli" / "summary.json").read_text())
    assert memory.raw["simulations"] == summary["simulations"]
    assert list(memory.summary.index) == ["sim1", "sim2", "sim3"]
    assert memory.summary.loc["sim2", "total_range_deg"] == summary["simulations"][1]["total_range_deg"]
    assert len(memory.ligaments) == 18 and set(memory.ligaments["simulation"]) == {"sim1", "sim2", "sim3"}


def small_study(tmp_path, samples):
    """experiments/monte_carlo.toml with its experiment's path made absolute."""
    text = (REPO / "experiments" / "monte_carlo.toml").read_text()
    text = text.replace('experiment = "study_base.toml"', f'experiment = "{REPO / "experiments" / "study_base.toml"}"')
    text = text.replace("samples = 10000", f"samples = {samples}").replace("bootstrap = 1000", "bootstrap = 50")
    path = tmp_path / "mc.toml"
    path.write_text(text)
    return path


def test_study_writes_what_talus_study_writes(tmp_path):
    path = small_study(tmp_path, 300)
    cli("study", path, "--out", tmp_path / "cli", "--threads", 2)
    result = talus.study(path, out=tmp_path / "py", threads=1)
    for name in ["samples.csv", "monte_carlo.csv", "summary.json"]:
        assert (tmp_path / "py" / name).read_bytes() == (tmp_path / "cli" / name).read_bytes(), name
    assert len(result.samples) == 300 and set(result.samples["status"]) <= {"ok", "partial", "failed"}
    assert list(result.indices.columns) == list(pd.read_csv(tmp_path / "cli" / "monte_carlo.csv").columns)
    assert result.summary["analysis"]["method"] == "monte-carlo" and result.second_order is None
    # The tables come from memory, not from the files the call wrote: the same values.
    on_disk = pd.read_csv(tmp_path / "cli" / "samples.csv", keep_default_na=False, na_values=["NaN"])
    pd.testing.assert_frame_equal(result.samples, on_disk, check_dtype=False, check_exact=True)
    pd.testing.assert_frame_equal(result.indices, pd.read_csv(tmp_path / "cli" / "monte_carlo.csv"), check_exact=True)
    memory = talus.study(path)
    assert memory.out is None
    pd.testing.assert_frame_equal(memory.samples, result.samples)


def test_ctrl_c_stops_a_study_and_a_resume_completes_it(tmp_path):
    # 20 000 samples take seconds at two threads; Ctrl-C comes 0.3 s in.
    total = 20000
    path = small_study(tmp_path, total)
    out = tmp_path / "interrupted"
    timer = threading.Timer(0.3, lambda: os.kill(os.getpid(), signal.SIGINT))
    # Python's own Ctrl-C handler, even where the process started with SIGINT ignored (a
    # background job of a non-interactive shell, as CI may run this).
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    started = time.monotonic()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt) as stopped:
            talus.study(path, out=out, threads=2)
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, previous)
    assert time.monotonic() - started < 20
    kept = pd.read_csv(out / "samples.csv")
    assert 0 < len(kept) < total, len(kept)
    assert "interrupted after" in str(stopped.value) or str(stopped.value) == ""
    resumed = talus.study(path, out=out, threads=2, resume=True)
    assert len(resumed.samples) == total
    cli("study", path, "--out", tmp_path / "whole", "--threads", 2)
    assert (out / "samples.csv").read_bytes() == (tmp_path / "whole" / "samples.csv").read_bytes()


def test_a_study_releases_the_gil(tmp_path):
    path = small_study(tmp_path, 1500)
    ticks = []
    done = threading.Event()

    def count():
        while not done.is_set():
            ticks.append(time.monotonic())
            time.sleep(0.001)

    counter = threading.Thread(target=count)
    counter.start()
    reports = []  # (time, samples done), from the study's progress as it computes
    talus.study(path, threads=1, progress=lambda done_, total: reports.append((time.monotonic(), done_)))
    finished = time.monotonic()
    done.set()
    counter.join()
    # Overlap, not speed: while the study computed (from its first report of finished samples
    # to its end), the other thread ran in every third of that time. A study that held the GIL
    # would leave it no tick inside the interval but at the study's own pauses.
    computing = [t for t, n in reports if n > 0]
    assert computing, reports
    start, end = computing[0], finished
    assert end - start > 0.05, (start, end)
    thirds = [sum(1 for t in ticks if start + k * (end - start) / 3 < t < start + (k + 1) * (end - start) / 3)
              for k in range(3)]
    assert all(n >= 3 for n in thirds), thirds


def funk(strain, a, b):
    return a * np.expm1(b * strain)


def funk_jacobian(strain, a, b):
    return np.column_stack([np.expm1(b * strain), a * strain * np.exp(b * strain)])


@pytest.mark.parametrize("weighting", ["none", "relative", "absolute"])
def test_fit_law_agrees_with_curve_fit(weighting):
    rng = np.random.default_rng(2019)
    worst = {"params": 0.0, "stderr": 0.0}
    for case in range(60):
        n = int(rng.integers(8, 60))
        strain = np.sort(rng.uniform(0.002, 0.12, n))
        a, b = rng.uniform(0.5, 20.0), rng.uniform(8.0, 40.0)
        clean = funk(strain, a, b)
        sigma = None if weighting == "none" else 0.01 * clean + rng.uniform(0.005, 0.02, n)
        noise = sigma if sigma is not None else 0.01 * clean + 0.01
        force = clean + rng.normal(0.0, 1.0, n) * noise
        fit = talus.fit_law(strain, force, sigma, absolute_sigma=weighting == "absolute")
        # curve_fit from the parameters the data were drawn with (independent of talus), and
        # from talus's answer (it must stay there: the same minimum).
        options = dict(sigma=sigma, absolute_sigma=weighting == "absolute", jac=funk_jacobian, method="lm",
                       ftol=1e-15, xtol=1e-15, gtol=1e-15, maxfev=10000)
        # MINPACK stops on a relative reduction of the RSS, which on these flat valleys (A and B
        # correlate near -0.999) leaves the parameters ~1e-8 off: restarted from its own answer
        # it moves on to the minimum, until a restart no longer moves it.
        popt = (a, b)
        for _ in range(4):
            popt, pcov = curve_fit(funk, strain, force, p0=popt, **options)
        popt2, _ = curve_fit(funk, strain, force, p0=(fit.params["A"].value, fit.params["B"].value), **options)
        for i, name in enumerate(["A", "B"]):
            p = fit.params[name]
            assert p.value == pytest.approx(popt[i], rel=1e-8), (case, name)
            assert p.value == pytest.approx(popt2[i], rel=1e-8), (case, name)
            assert p.stderr == pytest.approx(math.sqrt(pcov[i, i]), rel=1e-8), (case, name)
            worst["params"] = max(worst["params"], abs(p.value / popt[i] - 1))
            worst["stderr"] = max(worst["stderr"], abs(p.stderr / math.sqrt(pcov[i, i]) - 1))
        np.testing.assert_allclose(fit.covar, pcov, rtol=1e-7)
        assert fit.success and fit.nvarys == 2 and fit.ndata == n and fit.nfree == n - 2
        assert "A [N]" in fit.report() and fit.report() == fit.fit_report()
        np.testing.assert_allclose(fit.eval(strain), funk(strain, *popt), rtol=1e-8)
    print(f"fit_law vs curve_fit ({weighting}): worst relative difference {worst}")


def test_fit_law_report_is_the_clis(tmp_path):
    strain = np.array([0.01, 0.02, 0.03, 0.04, 0.05, 0.06])
    force = np.array([1.0, 2.2, 3.9, 6.1, 8.7, 12.4])
    data = tmp_path / "data.csv"
    data.write_text("strain,force_n\n" + "".join(f"{e},{f}\n" for e, f in zip(strain, force)))
    printed = cli("fit-law", data).stdout.splitlines()
    report = talus.fit_law(strain, force, name="data").report().splitlines()
    # The CLI's first line names the file, the package's the data's name; the rest is the same.
    assert printed[0] == report[0].replace("data", str(data), 1)
    assert printed[1:] == report[1:]


def test_editing_returns_a_new_atlas():
    atlas = talus.Atlas.from_toml(REPO / "atlas_geometry" / "borucka2019.toml")
    moved = atlas.shifted({"PTT.tfs.y": 1.0})
    assert moved["PTT.tfs.y"] == atlas["PTT.tfs.y"] + 1.0
    assert atlas.ligaments.loc["PTT", "tfs_y_mm"] == atlas["PTT.tfs.y"]
    assert moved.with_values({"PTT.tfs.y": atlas["PTT.tfs.y"]}).to_dict() == atlas.to_dict()
    assert talus.Atlas.from_dict(atlas.to_dict()).to_toml() == atlas.to_toml()
    assert len(atlas.parameters) > 40 and "medial.tcs_radius" in atlas.parameters
    assert list(atlas.contacts.index) == ["medial", "lateral"]


def expect(exception, call, **attributes):
    """The call raises `exception`, whose attributes hold the texts given (the field exactly),
    and whose message is not empty and names the field it gives."""
    with pytest.raises(exception) as raised:
        call()
    message = str(raised.value)
    assert message.strip(), f"an empty message from {exception.__name__}"
    for name, text in attributes.items():
        found = str(getattr(raised.value, name))
        # The field is the Python keyword (or the atlas entry) itself; the rest need only contain the text.
        assert found == text if name == "field" else text in found, (name, found, message)
        if name == "field":
            assert text in message, f"the message does not name the field {text!r}: {message!r}"
    return raised.value


def test_bad_input_raises_the_documented_exception(tmp_path):
    atlas = talus.Atlas.from_toml(REPO / "atlas_geometry" / "borucka2019.toml")
    calibration = atlas.calibrate()
    broken = tmp_path / "broken.toml"
    broken.write_text("[meta\nname = 1")
    e = expect(talus.ParseError, lambda: talus.Atlas.from_toml(broken), path="broken.toml")
    assert isinstance(e, ValueError) and isinstance(e, talus.TalusError)
    e = expect(talus.FileError, lambda: talus.Atlas.from_toml(tmp_path / "missing.toml"), path="missing.toml")
    assert isinstance(e, OSError)
    data = atlas.to_dict()
    data["ligament"][2]["tfs"][1] = float("nan")
    expect(talus.InvalidValueError, lambda: talus.Atlas.from_dict(data), field="ligament[2].tfs[1]")
    data = atlas.to_dict()
    del data["contact"][0]["tfs_radius"]
    expect(talus.ParseError, lambda: talus.Atlas.from_dict(data, source="subject7"), path="subject7")
    data = atlas.to_dict()
    data["contact"][0]["tcs_radius"] = 30.0  # male larger than female: no Hertz pair
    expect(talus.InvalidValueError, lambda: talus.Atlas.from_dict(data), field="tfs_radius", reason="r_a > r_b")
    expect(talus.InvalidValueError, lambda: atlas.calibrate(law="hooke"), field="law", value="hooke")
    expect(talus.InvalidValueError, lambda: atlas.calibrate(solver="newton"), field="solver")
    expect(talus.InvalidValueError, lambda: atlas.calibrate(multistart=0), field="multistart")
    expect(talus.InvalidValueError, lambda: atlas.calibrate(displacements=[[float("inf"), 0, 0]]), field="displacements[0][0]")
    expect(talus.InvalidValueError, lambda: atlas.shifted({"XYZ.tfs.y": 1.0}), value="XYZ")
    expect(talus.InvalidValueError, lambda: atlas.with_values({"PTT.tfs.y": float("nan")}), field="PTT.tfs.y")
    expect(talus.InvalidValueError, lambda: atlas["PTT.tfs.w"], field="path")
    expect(talus.InvalidValueError, lambda: talus.sweep(calibration, [0.0, 2e4]), field="loads[1]", value="20000")
    expect(talus.InvalidValueError, lambda: talus.sweep(calibration, [0.0, float("nan")]), field="loads[1]")
    expect(talus.InvalidValueError, lambda: talus.sweep(calibration, []), field="loads")
    expect(talus.InvalidValueError, lambda: talus.sweep(calibration, np.zeros((2, 2))), field="loads")
    expect(talus.InvalidValueError, lambda: talus.sweep(calibration), field="loads")
    expect(talus.InvalidValueError, lambda: talus.sweep(calibration, [1.0], moments=[1.0]), field="moments")
    expect(talus.InvalidValueError, lambda: talus.sweep(calibration, [1.0], axis="inversion"), field="axis")
    expect(talus.InvalidValueError, lambda: talus.sweep(calibration, [1.0], axis="sideways"), field="axis", value="sideways")
    expect(talus.InvalidValueError, lambda: talus.sweep(calibration, [1.0], direction=[1, 0, 0]), field="load")
    expect(talus.InvalidValueError, lambda: talus.sweep(calibration, [2e4], axis="anterior-drawer"), field="loads[0]")
    expect(talus.InvalidValueError, lambda: talus.sweep(calibration, angles=[200.0]), field="angles[0]")
    expect(talus.InvalidValueError, lambda: talus.steps(5, -5, 11), field="stop")
    expect(talus.FileError, lambda: talus.sweep(tmp_path / "nothing.json", [1.0]), path="nothing.json")
    expect(talus.InvalidValueError, lambda: talus.fit_law([0.01, 0.02], [1.0]), field="force")
    expect(talus.InvalidValueError, lambda: talus.fit_law([0.01, float("nan")], [1.0, 2.0]), field="strain[1]")
    expect(talus.InvalidValueError, lambda: talus.fit_law([0.01, 0.02], [1.0, float("inf")]), field="force[1]")
    expect(talus.InvalidValueError, lambda: talus.fit_law([0.01, 0.02, 0.03], [1.0, 2.0, 3.0], sigma=[1.0, 0.0, 1.0]), field="sigma[1]")
    expect(talus.InvalidValueError, lambda: talus.fit_law([0.01, 0.02, 0.03], [1.0, 2.0, 3.0], absolute_sigma=True), field="absolute_sigma")
    expect(talus.InvalidValueError, lambda: talus.fit_law([0.01, 0.02], [1.0, 2.0], law="spring"), field="law")
    expect(talus.InvalidValueError, lambda: talus.fit_law([0.01, 0.02, 0.03], [1.0, 2.0, 3.0], start=(-1.0, 2.0)), field="start")
    bad_experiment = tmp_path / "bad.toml"
    bad_experiment.write_text('name = "x"\natlas = "missing.toml"\n')
    expect(talus.TalusError, lambda: talus.run_experiment(bad_experiment))
    expect(talus.InvalidValueError, lambda: talus.study(small_study(tmp_path, 10), threads=0), field="threads")
    expect(talus.InvalidValueError, lambda: talus.study(small_study(tmp_path, 10), out=tmp_path / "s", resume=True, force=True), field="resume")


def test_the_example_script_draws_fig4_and_the_histogram(tmp_path):
    run = subprocess.run(
        [sys.executable, str(REPO / "examples" / "python_fig4_monte_carlo.py"), "--samples", "200", "--out", str(tmp_path)],
        capture_output=True, text=True, check=True,
    )
    for name in ["fig4.png", "monte_carlo_plantarflexion.png"]:
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", run.stdout
    assert len(pd.read_csv(tmp_path / "monte_carlo" / "samples.csv")) == 200


def test_help_teaches_inputs_outputs_and_units():
    for function, words in [(talus.sweep, ["N*m", "deg", "theta_deg", "accepted", "angles"]),
                            (talus.fit_law, ["strain", "[N]", "sigma", "absolute_sigma"]),
                            (talus.study, ["samples", "threads", "Ctrl-C", "resume"]),
                            (talus.Atlas.calibrate, ["law", "displacements", "[mm]"])]:
        for word in words:
            assert word in function.__doc__, (function.__name__, word)


def test_frames_without_pandas_block_api_are_the_same(monkeypatch):
    # pandas before 3.0 has no create_dataframe_from_blocks: the frame is built column by column.
    calibration = talus.Atlas.from_toml(REPO / "atlas_geometry" / "borucka2019.toml").calibrate()
    loads = talus.steps(-5, 5, 51)
    fast = talus.sweep(calibration, loads), calibration.params, calibration.targets
    monkeypatch.setattr(talus, "_from_blocks", None)
    slow = talus.sweep(calibration, loads), calibration.params, calibration.targets
    for a, b in zip(fast, slow):
        pd.testing.assert_frame_equal(a, b)


def test_frames_of_one_layout_do_not_share_their_labels():
    # The column and row Index of a layout are built once, but each frame owns a view of them:
    # naming (or renaming in place) one frame's axes leaves the next frame's alone.
    calibration = talus.Atlas.from_toml(REPO / "atlas_geometry" / "borucka2019-map.toml").calibrate()
    first = talus.sweep(calibration, talus.steps(-1, 1, 5))
    first.columns.name, first.index.name = "quantity", "step"
    first.columns = [c.upper() for c in first.columns]
    second = talus.sweep(calibration, talus.steps(-1, 1, 5))
    assert (second.columns.name, second.index.name) == (None, None)
    assert list(second.columns[:2]) == ["m_ext_nm", "theta_deg"]
    assert calibration.params.columns.name is None


def test_an_unusable_calibration_writes_its_tables_and_raises(tmp_path):
    # Blankevoort's law by Gauss-Newton on (A, B): PTT's normal matrix is singular, the fit aborts.
    atlas_path = REPO / "atlas_geometry" / "borucka2019.toml"
    run = cli("calibrate", atlas_path, "--law", "blankevoort", "--solver", "gauss-newton", "--no-projection",
              "--out", tmp_path / "cli.json", check=False)
    assert run.returncode != 0 and not (tmp_path / "cli.json").exists()
    calibration = talus.Atlas.from_toml(atlas_path).calibrate(law="blankevoort", solver="gauss-newton", projection=False)
    assert not calibration.usable and "NOT CONVERGED" in calibration.unusable_reason
    e = expect(talus.UnusableFitError, lambda: calibration.to_json(tmp_path / "py.json"), entry="PTT")
    assert "no " in str(e) and not (tmp_path / "py.json").exists()
    for suffix in [".csv", "_targets.csv"]:
        assert (tmp_path / f"py{suffix}").read_bytes() == (tmp_path / f"cli{suffix}").read_bytes(), suffix
    csv_equals_frame(tmp_path / "cli.csv", calibration.params)
    expect(talus.SolverError, lambda: talus.sweep(calibration, [1.0]))
    expect(talus.SolverError, lambda: calibration.to_dict())


def test_many_sweeps_in_one_call_are_each_sweep_as_talus_sweep_gives_it():
    """talus.sweeps: one long DataFrame, keyed, each key's rows equal to talus.sweep's table of
    that calibration at its loads, whatever the thread count."""
    atlas = talus.Atlas.from_toml(REPO / "atlas_geometry" / "borucka2019-plausible.toml")
    calibrations = {f"PTT.tfs.y{d:+}": atlas.shifted({"PTT.tfs.y": d}).calibrate() for d in (-1.0, 0.0, 1.0)}
    sets = [talus.steps(-5, 5, 21), talus.steps(0, 2, 5), talus.steps(-1, 0, 3)]
    for threads in (1, 2, None):
        table = talus.sweeps(calibrations, sets, threads=threads)
        assert list(table["key"].cat.categories) == list(calibrations) and table.columns[0] == "key"
        for (key, c), loads in zip(calibrations.items(), sets):
            alone = talus.sweep(c, loads)
            mine = table[table["key"] == key].drop(columns="key").reset_index(drop=True)
            pd.testing.assert_frame_equal(mine, alone)
    # One set for every calibration; a list keys by position.
    same = talus.sweeps(list(calibrations.values()), talus.steps(-5, 5, 11))
    assert list(same["key"].cat.categories) == ["0", "1", "2"] and len(same) == 33
    with pytest.raises(talus.InvalidValueError, match="threads"):
        talus.sweeps(calibrations, talus.steps(-5, 5, 11), threads=0)
    with pytest.raises(talus.InvalidValueError, match="loads"):
        talus.sweeps(calibrations, sets[:2])
    with pytest.raises(TypeError, match=r"calibrations\[1\]"):
        talus.sweeps([calibrations["PTT.tfs.y+0.0"], "fitted.json"], [0.0])
