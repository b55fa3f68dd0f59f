"""The argument layer's property test: every public function and method of talus, called with
one argument replaced by a value of a wrong type or out of range (drawn by hypothesis), either
works or raises TypeError or one of talus's errors, and the error names the argument (its
keyword, or the file it named). Nothing else may come out: no OverflowError, no bare ValueError
or TypeError from the binding, no panic."""

import inspect
import math
import os
import tempfile
import warnings
from pathlib import Path

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

import talus  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
ATLAS = REPO / "atlas_geometry" / "borucka2019.toml"
PAPER = REPO / "experiments" / "paper.toml"

#: Values of every wrong kind: no type talus takes for every keyword, and out-of-range values of
#: the types it does take. Texts are short letters only, so that a text taken as a folder name
#: writes inside the test's working folder.
WRONG = st.one_of(
    st.none(),
    st.booleans(),
    st.builds(complex, st.floats(-10, 10), st.floats(0.5, 10)),
    st.sampled_from([-1, -(2**63), 2**64, 2**70, 2**200]),
    st.sampled_from([math.nan, math.inf, -math.inf, 1e308 * 10, -0.0, 2.5, 1e300]),
    st.text(alphabet="abcXYZ", min_size=0, max_size=4),
    st.binary(max_size=3),
    st.just(object()),
    st.lists(st.text(alphabet="ab", max_size=2), max_size=3),
    st.lists(st.sampled_from([1.0, math.nan, True, "x", None]), max_size=4),
    st.builds(lambda: (x for x in [0.0, 1.0])),
    st.dictionaries(st.text(alphabet="ab", max_size=2), st.integers(-2, 2), max_size=2),
    st.builds(lambda: np.array([1 + 2j, 3j])),
    st.builds(lambda: np.array([[1.0, 2.0], [3.0, 4.0]])),
    st.builds(lambda: np.array([True, False])),
    st.builds(lambda: np.float64("nan")),
    st.builds(lambda: np.int64(-5)),
)


class Fixture:
    """The files the calls read: built once, in a temporary folder that is the working folder
    while the test runs."""

    def __init__(self, root: Path):
        self.root = root
        self.atlas = talus.Atlas.from_toml(ATLAS)
        self.calibration = self.atlas.calibrate()
        self.fitted = root / "fitted.json"
        self.calibration.to_json(self.fitted)
        self.run = talus.run_experiment(PAPER, root / "run", figures=False)
        self.study = root / "oat.toml"
        self.study.write_text(
            f'name = "oat"\ndescription = "one coordinate"\nexperiment = "{REPO / "experiments" / "study_base.toml"}"\n'
            'method = "one-at-a-time"\noutputs = ["sim2.plantarflexion_deg"]\n'
            '[[parameter]]\npattern = "ATT.tfs.x"\nscale = 1.0\n'
        )
        self.shards = [root / "shard1", root / "shard2"]
        for k, shard in enumerate(self.shards, 1):
            talus.study(self.study, shard=(k, 2), out=shard, progress=False)
        self.identify = root / "id.toml"
        self.identify.write_text(
            f'name = "quick"\ndescription = "one coordinate"\nexperiment = "{PAPER}"\natlas = "{ATLAS}"\n'
            'starts = 1\nmax_iterations = 30\n[[parameter]]\npattern = "ATT.tfs.x"\nbound = 1.0\n'
            '[[target]]\noutput = "sim2.plantarflexion_deg"\nvalue = 35.0\n'
            '[anatomy]\nsimulation = "sim2"\nweight = 0.1\n'
        )
        talus.identify(self.identify, root / "id")
        self.subjects = root / "subjects"
        self.subjects.mkdir()
        (self.subjects / "s1.toml").write_text(ATLAS.read_text())
        self.osim = talus.export_osim(self.fitted, root / "m.osim")[0].spatial
        self.law = talus.fit_law([0.01, 0.02, 0.03, 0.04], [1.0, 2.2, 3.9, 6.1])


def calls(f: Fixture):
    """Each public callable with arguments that work: (name, callable, keyword arguments)."""
    strain = np.array([0.01, 0.02, 0.03, 0.04])
    force = np.array([1.0, 2.2, 3.9, 6.1])
    return [
        ("Atlas.from_toml", talus.Atlas.from_toml, {"path": ATLAS}),
        ("Atlas.from_dict", talus.Atlas.from_dict, {"data": f.atlas.to_dict(), "source": "d"}),
        ("Atlas.__getitem__", lambda path: f.atlas[path], {"path": "PTT.tfs.y"}),
        ("Atlas.with_values", f.atlas.with_values, {"values": {"PTT.tfs.y": 10.0}}),
        ("Atlas.shifted", f.atlas.shifted, {"deltas": {"PTT.tfs.y": 1.0}}),
        ("Atlas.calibrate", f.atlas.calibrate,
         {"law": "funk", "displacements": [[4.0, 0, 0], [0, 4.0, 0]], "solver": "lm", "multistart": 1, "seed": 0,
          "projection": True}),
        ("Calibration.from_json", talus.Calibration.from_json, {"path": f.fitted}),
        ("Calibration.to_json", f.calibration.to_json, {"path": f.root / "written.json"}),
        ("steps", talus.steps, {"start": -1.0, "stop": 1.0, "num": 5}),
        ("sweep", talus.sweep,
         {"calibration": f.calibration, "loads": [0.0, 0.5], "axis": "plantarflexion", "point_mm": None, "axial_n": 0.0}),
        ("sweep (angles)", talus.sweep, {"calibration": f.fitted, "angles": [0.0, 5.0]}),
        ("sweeps", talus.sweeps,
         {"calibrations": {"a": f.calibration, "b": f.calibration}, "loads": [[0.0, 0.5], [0.0, 1.0]], "axis": None,
          "point_mm": None, "axial_n": 0.0, "threads": 1}),
        ("sweeps (angles)", talus.sweeps, {"calibrations": [f.calibration], "angles": [0.0, 5.0]}),
        ("sweeps (direction)", talus.sweeps,
         {"calibrations": [f.calibration], "loads": [0.0, 10.0], "direction": [1.0, 0.0, 0.0], "load": "force"}),
        ("sweep (direction)", talus.sweep,
         {"calibration": f.calibration, "loads": [0.0, 10.0], "direction": [1.0, 0.0, 0.0], "load": "force"}),
        ("spatial_sweep", talus.spatial_sweep,
         {"atlas": f.atlas, "loads": [0.0, 1.0], "axis": "inversion", "plantarflexion_deg": 0.0, "axial_n": 0.0,
          "cut": ["ATF"], "dof": "six", "law": "funk", "point_mm": None, "direction": None, "load": None}),
        ("ExperimentRun.figure", f.run.figure, {"simulation": "sim2", "kind": "theta"}),
        ("run_experiment", talus.run_experiment, {"path": PAPER, "out": None, "figures": False, "force": False, "atlas": None}),
        ("study", talus.study,
         {"path": f.study, "samples": None, "seed": 3, "threads": 1, "out": None, "resume": False, "force": False,
          "shard": None, "samples_from": None, "export_salib": False, "figures": False, "progress": False}),
        ("merge_shards", talus.merge_shards,
         {"shards": f.shards, "out": f.root / "merged", "threads": 1, "force": False, "figures": False}),
        ("identify", talus.identify, {"path": f.identify, "out": f.root / "id2", "force": False}),
        ("promote", talus.promote, {"folder": f.root / "id", "to": f.root / "promoted.toml", "force": False}),
        ("tradeoff", talus.tradeoff,
         {"path": f.identify, "weights": [0.0], "out": f.root / "tradeoff", "references": [], "figures": False,
          "force": False}),
        ("batch", talus.batch,
         {"atlases": f.subjects, "out": f.root / "batch", "experiment": None, "force": False, "progress": False}),
        ("export_osim", talus.export_osim, {"source": f.fitted, "out": f.root / "e.osim"}),
        ("import_osim", talus.import_osim,
         {"model": f.osim, "out": f.root / "imported.toml", "ligaments": None, "tfs_bodies": ["TFS"],
          "tcs_bodies": ["TCS"], "stiffness": None, "side": "right"}),
        ("report", talus.report, {"results": f.root / "run", "measured": None, "simulation": None}),
        ("selftest", talus.selftest, {"suite": "mgh", "dir": None}),
        ("fit_law", talus.fit_law,
         {"strain": strain, "force": force, "sigma": None, "law": "funk", "start": None, "absolute_sigma": False,
          "solver": "lm", "multistart": 1, "seed": 0, "projection": True, "name": "data"}),
        ("LawFit.eval", f.law.eval, {"strain": strain}),
        ("Study", talus.Study,
         {"name": "s", "experiment": REPO / "experiments" / "study_base.toml", "method": "one-at-a-time",
          "outputs": ["sim2.plantarflexion_deg"], "parameters": [{"pattern": "ATT.tfs.x", "scale": 1.0}]}),
        ("Study.from_dict", talus.Study.from_dict, {"data": talus.Study.from_toml(f.study).to_dict()}),
        ("Study.from_toml", talus.Study.from_toml, {"path": f.study}),
        ("Experiment", talus.Experiment,
         {"name": "e", "atlas": REPO / "atlas_geometry" / "borucka2019.toml",
          "simulations": [{"name": "sim2", "from_nm": -5.0, "to_nm": 5.0, "steps": 5}],
          "spatial": [{"name": "inversion", "axis": "inversion", "from_nm": 0.0, "to_nm": 5.0, "steps": 3}]}),
        ("Experiment.from_dict", talus.Experiment.from_dict, {"data": talus.Experiment.from_toml(PAPER).to_dict()}),
        ("Experiment.from_toml", talus.Experiment.from_toml, {"path": PAPER}),
    ]


@pytest.fixture(scope="module")
def fixture():
    with tempfile.TemporaryDirectory(prefix="talus-args-") as tmp:
        here = os.getcwd()
        os.chdir(tmp)
        try:
            yield Fixture(Path(tmp))
        finally:
            os.chdir(here)


def public_callables():
    """The names of every public function and method of talus (what the table must cover)."""
    names = {n for n in talus.__all__ if inspect.isfunction(getattr(talus, n))} - {"plot"}  # plot is report
    for cls in (talus.Atlas, talus.Calibration, talus.ExperimentRun, talus.LawFit, talus.Study, talus.Experiment):
        inherited = {n: m for base in reversed(cls.__mro__[:-1]) for n, m in vars(base).items()}
        for n, member in inherited.items():
            if (not n.startswith("_") or n == "__getitem__") and (
                    inspect.isfunction(member) or isinstance(member, classmethod)):
                names.add(f"{cls.__name__}.{n}")
    return names


def test_the_table_covers_every_public_function_and_every_keyword(fixture):
    table = calls(fixture)
    assert len(table) == CALLS
    covered = {name.split(" ")[0] for name, _, _ in table}
    quiet = {"Atlas.to_dict", "Atlas.to_toml", "Calibration.to_dict", "LawFit.best_values", "LawFit.report",
             "LawFit.fit_report", "output_families", "Study.to_dict", "Study.to_toml", "Study.check",
             "Experiment.to_dict", "Experiment.to_toml", "Experiment.check"}  # no arguments
    assert public_callables() - quiet <= covered, sorted(public_callables() - quiet - covered)
    keywords: dict = {}
    for name, call, kwargs in table:
        keywords.setdefault(name.split(" ")[0], (call, set()))[1].update(kwargs)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            call(**kwargs)  # the baseline works
    for name, (call, given_) in keywords.items():
        if name == "Atlas.__getitem__":
            continue
        params = {n for n, p in inspect.signature(call).parameters.items()
                  if n not in ("self", "cls", "moments") and p.kind != inspect.Parameter.VAR_KEYWORD}
        assert params <= given_, (name, sorted(params - given_))


def names_argument(message: str, keyword: str, value, kwargs) -> bool:
    """Whether an error names the argument: its keyword (`keyword`, `keyword[0]`…), or the
    file or text it was (a path that does not exist names itself); a dict's content is named by
    the `source` that names the dict."""
    if f"`{keyword}" in message:
        return True
    if keyword == "data" and "source" in kwargs and message.startswith(f"{kwargs['source']}: "):
        return True
    if value is None and "give the" in message:  # None is "not given": the refusal asks for what is missing
        return True
    texts = value if isinstance(value, list) else [value]
    return any(isinstance(v, (str, os.PathLike)) and str(v) != "" and os.fspath(v) in message for v in texts)


#: How many calls the table holds (the coverage test checks it).
CALLS = 36


@pytest.mark.parametrize("index", range(CALLS))
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture],
          derandomize=True)
@given(data=st.data())
def test_a_wrong_argument_raises_type_error_or_talus_error_naming_it(fixture, index, data):
    table = calls(fixture)
    name, call, kwargs = table[index]
    keyword = data.draw(st.sampled_from(sorted(kwargs)))
    value = data.draw(WRONG)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            call(**{**kwargs, keyword: value})
    except (TypeError, talus.TalusError) as e:
        message = str(e)
        assert message.startswith("talus.") or isinstance(e, talus.TalusError), f"{name}({keyword}={value!r}): {message}"
        assert names_argument(message, keyword, value, kwargs), (
            f"{name}({keyword}={value!r}) does not name `{keyword}`: {type(e).__name__}: {message}")
    except Exception as e:  # noqa: BLE001 - exactly what the property forbids
        pytest.fail(f"{name}({keyword}={value!r}) raised {type(e).__name__}: {e}")
