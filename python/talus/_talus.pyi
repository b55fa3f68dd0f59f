"""Type stubs of talus._talus, the compiled half of the package (python/src/). Use the
public API in talus/__init__.py; these functions return tables as ``(names, rows, blocks)``,
the block structure of a DataFrame (see ``talus._frame``)."""

from pathlib import Path
from typing import Any, Callable, final

import numpy as np
import numpy.typing as npt

__version__: str
__all__ = [
    "__version__",
    "Atlas",
    "Calibration",
    "RunOutput",
    "Identified",
    "TradeoffOutput",
    "BatchOutput",
    "ImportOutput",
    "sweep",
    "sweeps",
    "spatial_sweep",
    "output_families",
    "steps",
    "sweep_seconds",
    "run_experiment",
    "study",
    "file_toml",
    "file_json",
    "check_file",
    "merge_shards",
    "identify",
    "promote",
    "tradeoff",
    "batch",
    "export_osim",
    "import_osim",
    "plot",
    "selftest",
    "fit_law",
    "law_force",
]

_Block = tuple[str, npt.NDArray[Any], npt.NDArray[np.int64], npt.NDArray[np.bool_] | None]
_Table = tuple[tuple[str, ...], int, list[_Block]]
# A study's rows by column: names, index, status, message, and the perturbations and outputs
# row-major.
_SampleColumns = tuple[list[str], list[int], list[str], list[str], npt.NDArray[np.float64]]

@final
class Atlas:
    @staticmethod
    def from_toml(path: str) -> Atlas: ...
    @staticmethod
    def from_json(text: str, source: str) -> Atlas: ...
    def to_json(self) -> str: ...
    def to_toml(self) -> str: ...
    @property
    def name(self) -> str: ...
    @property
    def source(self) -> str: ...
    def ligament_columns(self) -> _Table: ...
    def contact_columns(self) -> _Table: ...
    def parameters(self) -> list[str]: ...
    def get(self, path: str) -> float: ...
    def edited(self, values: list[tuple[str, float]], shift: bool) -> Atlas: ...
    def calibrate(
        self,
        law: str,
        displacements: list[list[float]] | None,
        solver: str,
        multistart: int,
        seed: int,
        projection: bool,
    ) -> Calibration: ...

@final
class Calibration:
    @staticmethod
    def from_json(path: str) -> Calibration: ...
    def fit_columns(self) -> _Table: ...
    def target_columns(self) -> _Table: ...
    @property
    def usable(self) -> bool: ...
    @property
    def unusable_reason(self) -> str | None: ...
    @property
    def law(self) -> str: ...
    @property
    def atlas(self) -> Atlas: ...
    def fitted_json(self) -> str: ...
    def write(self, path: str) -> None: ...

_PlanarLoad = tuple[str | None, list[float] | None, str | None, list[float] | None, float]

def sweep(
    calibration: Calibration, values: npt.NDArray[np.float64], keyword: str, angle: bool, load: _PlanarLoad
) -> _Table: ...
def sweeps(
    calibrations: list[Calibration],
    values: list[npt.NDArray[np.float64]],
    keys: list[str],
    keyword: str,
    angle: bool,
    load: _PlanarLoad,
    threads: int | None,
) -> _Table: ...
def spatial_sweep(
    atlas: Atlas,
    values: npt.NDArray[np.float64],
    keyword: str,
    axis: str | None,
    direction: list[float] | None,
    load: str | None,
    point_mm: list[float] | None,
    plantarflexion_deg: float | None,
    axial_n: float,
    cut: list[str],
    dof: str,
    law: str,
) -> _Table: ...
def output_families() -> list[tuple[str, str, str]]: ...
def sweep_seconds(calibration: Calibration, moments: list[float], repeats: int, table: bool) -> list[float]: ...
def steps(start: float, stop: float, num: int) -> npt.NDArray[np.float64]: ...
@final
class RunOutput:
    """What ``run_experiment`` hands back: summary.json's text, the tables by name, the load
    steps not accepted, the warnings and spatial/summary.json's text."""

    @property
    def summary(self) -> str: ...
    @property
    def simulations(self) -> list[tuple[str, _Table]]: ...
    @property
    def calibrations(self) -> list[tuple[str, _Table, _Table]]: ...
    @property
    def failures(self) -> list[str]: ...
    @property
    def warnings(self) -> list[str]: ...
    @property
    def spatial(self) -> list[tuple[str, _Table]]: ...
    @property
    def spatial_summary(self) -> str | None: ...

def run_experiment(
    path: str, out: str | None, figures: bool, force: bool, atlas: Atlas | None = None
) -> RunOutput: ...
def study(
    path: str,
    out: str,
    samples: int | None,
    seed: int | None,
    threads: int | None,
    resume: bool,
    force: bool,
    shard: tuple[int, int] | None,
    samples_from: str | None,
    export_salib: bool,
    figures: bool,
    progress: Callable[[int, int], object] | None,
) -> tuple[str, str, _SampleColumns, list[tuple[str, list[str], list[list[str]]]]]: ...
def merge_shards(
    shards: list[str], out: str, threads: int | None, force: bool, figures: bool
) -> tuple[str, _SampleColumns, list[tuple[str, list[str], list[list[str]]]]]: ...
@final
class Identified:
    """What ``identify`` hands back: identify.json's text, the printed report, the atlas at
    the last point, where it was written and copied."""

    @property
    def record(self) -> str: ...
    @property
    def report(self) -> str: ...
    @property
    def atlas(self) -> Atlas: ...
    @property
    def atlas_path(self) -> Path | None: ...
    @property
    def copy(self) -> Path | None: ...

def identify(path: str, out: str, force: bool) -> Identified: ...
def promote(folder: str, to: str, force: bool) -> Path: ...
def file_toml(kind: str, json: str, source: str) -> str: ...
def file_json(kind: str, text: str, source: str) -> str: ...
def check_file(kind: str, text: str, path: str) -> None: ...
@final
class TradeoffOutput:
    """What ``tradeoff`` hands back: tradeoff.json's points (JSON text), the chosen index and
    each weight's atlas file."""

    @property
    def points(self) -> str: ...
    @property
    def chosen(self) -> int | None: ...
    @property
    def atlases(self) -> list[Path]: ...

def tradeoff(
    path: str, weights: list[float], references: list[str], out: str, figures: bool, force: bool
) -> TradeoffOutput: ...
@final
class BatchOutput:
    """What ``batch`` hands back: batch.csv's header and rows, the failed and partial subjects."""

    @property
    def header(self) -> list[str]: ...
    @property
    def rows(self) -> list[list[str]]: ...
    @property
    def failed(self) -> list[str]: ...
    @property
    def partial(self) -> list[str]: ...

def batch(
    atlases: str, experiment: str | None, out: str, force: bool, progress: Callable[[int, int], object] | None
) -> BatchOutput: ...
def export_osim(source: str, out: str | None) -> list[tuple[Path, Path, Path]]: ...
@final
class ImportOutput:
    """What ``import_osim`` hands back: the atlas, the law its elements carry and the notes."""

    @property
    def atlas(self) -> Atlas: ...
    @property
    def law(self) -> str | None: ...
    @property
    def notes(self) -> list[str]: ...

def import_osim(
    model: str,
    out: str,
    ligaments: list[str] | None,
    tfs_bodies: list[str],
    tcs_bodies: list[str],
    stiffness: tuple[float, float] | None,
    side: str,
) -> ImportOutput: ...
def plot(results: str, measured: str | None, simulation: str | None) -> list[tuple[str, str, str]]: ...
def selftest(suite: str, dir: str | None) -> tuple[str, list[str]]: ...
def fit_law(
    strain: npt.NDArray[np.float64],
    force: npt.NDArray[np.float64],
    sigma: npt.NDArray[np.float64] | None,
    law: str,
    start: tuple[float, float] | None,
    absolute_sigma: bool,
    solver: str,
    multistart: int,
    seed: int,
    projection: bool,
    name: str,
) -> tuple[str, str]: ...
def law_force(law: str, a: float, b: float, strain: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]: ...
