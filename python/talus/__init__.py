"""talus: identify the parameters of planar joint models from 3D anatomy, then use them.

The planar ankle of Borucka & Ciszkiewicz (Materials 2019, 12(16):2621), from Python: the same
library as the ``talus`` command, with NumPy arrays in and pandas DataFrames out.

Units: mm, N, N*mm and MPa inside; external moments in N*m. Sign: a negative moment is
dorsiflexion, a positive one plantarflexion, and ``theta_deg`` is reported in that sense
(plantarflexion positive), which is a negative rotation about z (x anterior, y superior).

    >>> import numpy as np, talus
    >>> atlas = talus.Atlas.from_toml("atlas_geometry/borucka2019-map.toml")
    >>> calibration = atlas.calibrate()                  # Funk law, the paper's +-4 mm targets
    >>> calibration.params[["A_n", "B", "A_se_n", "status"]]
    >>> table = talus.sweep(calibration, np.linspace(-5, 5, 51))   # the paper's simulation #2

Errors are :class:`TalusError` subclasses that carry the library's message (file, field,
value): :class:`InvalidValueError`, :class:`ParseError`, :class:`FileError`,
:class:`UnusableFitError`, :class:`SolverError`. Long computations release the GIL; Ctrl-C
stops a :func:`study` after the samples being evaluated, keeping what it finished.
"""

from __future__ import annotations

import csv
import functools
import io
import json
import math
import os
import tempfile
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np
import pandas as pd

from . import _talus
from ._args import Args
from ._args import invalid as _invalid_arg
from ._errors import (
    FileError,
    InvalidValueError,
    ParseError,
    SolverError,
    TalusError,
    UnstableEquilibriumWarning,
    UnusableFitError,
)

__version__: str = _talus.__version__

__all__ = [
    "UnstableEquilibriumWarning",
    "Atlas",
    "BatchResult",
    "Calibration",
    "ExperimentRun",
    "Exported",
    "FigureFile",
    "FileError",
    "IdentifyResult",
    "ImportedAtlas",
    "InvalidValueError",
    "LawFit",
    "Parameter",
    "ParseError",
    "ShardResult",
    "SolverError",
    "Experiment",
    "Study",
    "StudyResult",
    "TalusError",
    "TradeoffResult",
    "UnusableFitError",
    "batch",
    "export_osim",
    "fit_law",
    "identify",
    "import_osim",
    "merge_shards",
    "plot",
    "promote",
    "report",
    "run_experiment",
    "selftest",
    "steps",
    "study",
    "spatial_sweep",
    "output_families",
    "sweep",
    "sweeps",
    "tradeoff",
]

PathLike = "str | os.PathLike[str]"


try:  # pandas >= 3.0: a DataFrame straight from its blocks, without copies or type inference
    from pandas.api.internals import create_dataframe_from_blocks as _from_blocks
except ImportError:  # pragma: no cover - older pandas builds the frame column by column
    _from_blocks = None


@functools.lru_cache(maxsize=256)
def _index(labels: tuple[str, ...] | int) -> pd.Index:
    """The column Index of a table layout (names) or the RangeIndex of its rows (a count),
    built once: pandas takes ~60 us to build an Index of 31 names, more than half the sweep
    itself. Each frame gets a view of it (~2 us), so that setting ``df.columns.name`` on one
    frame leaves the others alone."""
    return pd.RangeIndex(labels) if isinstance(labels, int) else pd.Index(labels)


def _frame(table: tuple) -> pd.DataFrame:
    """A DataFrame from the compiled module's ``(names, rows, blocks)`` (see ``table_to_py``):
    numbers, integers and booleans as NumPy blocks, text as object columns, and columns with
    absent counts or booleans as pandas' nullable ``Int64`` and ``boolean``."""
    names, rows, blocks = table
    arrays = []
    for kind, data, positions, mask in blocks:
        if kind == "Int64":
            data = pd.arrays.IntegerArray(data, mask)
        elif kind == "boolean":
            data = pd.arrays.BooleanArray(data, mask)
        arrays.append((data, positions))
    if _from_blocks is not None:
        return _from_blocks(arrays, index=_index(rows).view(), columns=_index(names).view())
    columns = {}
    for data, positions in arrays:
        if data.ndim == 1:
            columns[positions[0]] = data
        else:  # text stays an object column, as in the block path
            columns.update((p, pd.Series(row, dtype=row.dtype, copy=False)) for p, row in zip(positions, data))
    return pd.DataFrame({names[i]: columns[i] for i in range(len(names))}, copy=False)


def _non_finite(value: Any, where: str) -> str | None:
    """The path of the first non-finite number in nested dicts and lists, if any."""
    if isinstance(value, float) and not math.isfinite(value):
        return where
    if isinstance(value, Mapping):
        for k, v in value.items():
            found = _non_finite(v, f"{where}.{k}" if where else str(k))
            if found:
                return found
    elif isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            found = _non_finite(v, f"{where}[{i}]")
            if found:
                return found
    return None


_invalid = _invalid_arg

#: multistart's range in the compiled module (u32).
_U32_MAX = 2**32 - 1


class Atlas:
    """An atlas: the 3D attachments of each ligament on the TFS and the TCS [mm], its literature
    stiffness (A [N], B) and reference strain, and the contact spheres (centres and radii [mm],
    E [MPa], nu). Immutable: :meth:`with_values` and :meth:`shifted` return a new atlas."""

    __slots__ = ("_inner",)

    def __init__(self, inner: _talus.Atlas):
        self._inner = inner

    @classmethod
    def from_toml(cls, path: str | os.PathLike[str]) -> Atlas:
        """Reads an atlas TOML file (see ``atlas_geometry/borucka2019.toml``). Raises
        :class:`ParseError` or :class:`InvalidValueError` naming the file, entry and field."""
        return cls(_talus.Atlas.from_toml(Args("Atlas.from_toml").path("path", path)))

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], source: str = "<dict>") -> Atlas:
        """An atlas from a dict with the TOML file's keys (``meta``, ``ligament``: a list of
        ligaments, ``contact``: a list of contact pairs), as :meth:`to_dict` returns; ``source``
        names it in error messages."""
        args = Args("Atlas.from_dict")
        if not isinstance(data, Mapping):
            raise TypeError(f"talus.Atlas.from_dict: argument: `data` = {data!r:.80}: expected a dict, not {type(data).__name__}")
        source = args.text("source", source)
        bad = _non_finite(data, "")
        if bad:
            raise _invalid("Atlas.from_dict", bad, "non-finite number", "every number of an atlas must be finite")
        try:
            text = json.dumps(data)
        except TypeError as e:
            raise _invalid("Atlas.from_dict", "data", type(data).__name__, f"not JSON-like: {e}") from None
        return cls(_talus.Atlas.from_json(text, source))

    def to_dict(self) -> dict[str, Any]:
        """The atlas as a dict with the TOML file's keys."""
        return json.loads(self._inner.to_json())

    def to_toml(self) -> str:
        """The atlas as TOML text, as ``talus identify`` writes one."""
        return self._inner.to_toml()

    @property
    def name(self) -> str:
        """The atlas's name (``[meta] name``)."""
        return self._inner.name

    @property
    def ligaments(self) -> pd.DataFrame:
        """One row per ligament, indexed by ``ligament`` (as :attr:`Calibration.params` is):
        ``tfs_{x,y,z}_mm``, ``tcs_{x,y,z}_mm``, ``A_n``, ``B``, ``reference_strain``,
        ``length_3d_mm`` (at neutral) and ``source``."""
        return _frame(self._inner.ligament_columns()).set_index("ligament")

    @property
    def contacts(self) -> pd.DataFrame:
        """One row per contact pair, indexed by ``contact``: ``tfs_center_{x,y,z}_mm``,
        ``tfs_radius_mm`` (female), ``tcs_center_{x,y,z}_mm``, ``tcs_radius_mm`` (male),
        ``E_mpa``, ``nu``, ``penetration_mm`` (at neutral) and ``source``."""
        return _frame(self._inner.contact_columns()).set_index("contact")

    @property
    def parameters(self) -> list[str]:
        """Every parameter path: ``PTT.tfs.y``, ``medial.tcs_radius``, ``ATT.A``…"""
        return self._inner.parameters()

    def __getitem__(self, path: str) -> float:
        """The value of a parameter path, e.g. ``atlas["PTT.tfs.y"]`` [mm]."""
        return self._inner.get(Args("Atlas[]").text("path", path))

    def with_values(self, values: Mapping[str, float]) -> Atlas:
        """A new atlas with the parameters set, e.g. ``atlas.with_values({"PTT.tfs.y": 12.5})``."""
        return Atlas(self._inner.edited(list(Args("Atlas.with_values").mapping("values", values).items()), False))

    def shifted(self, deltas: Mapping[str, float]) -> Atlas:
        """A new atlas with the parameters moved, e.g. ``atlas.shifted({"PTT.tfs.y": 1.0})``
        (the paper's simulation #3)."""
        return Atlas(self._inner.edited(list(Args("Atlas.shifted").mapping("deltas", deltas).items()), True))

    def calibrate(
        self,
        law: str = "funk",
        displacements: Sequence[Sequence[float]] | np.ndarray | None = None,
        solver: str = "lm",
        *,
        multistart: int = 1,
        seed: int = 0,
        projection: bool = True,
    ) -> Calibration:
        """Calibrates the atlas: the 3D targets under each TCS displacement, then per ligament
        the planar (A, B) of Eq. 10, as ``talus calibrate`` does.

        law: ``"funk"`` (F = A(exp(B eps) - 1)), ``"literal"`` (A exp(B eps - 1), as printed)
            or ``"blankevoort"``.
        displacements: TCS translations [mm], rows (dx, dy, dz); default the paper's four,
            +-4 mm along x and y.
        solver: ``"lm"`` (default), ``"gauss-newton"``, ``"trust-region"``, ``"nelder-mead"``.
        multistart, seed: starts of a seeded Latin hypercube (1: from the literature values).
        projection: LM on B with A eliminated (variable projection); False runs it on (A, B).
        """
        args = Args("Atlas.calibrate")
        d = None
        if displacements is not None:
            if isinstance(displacements, np.ndarray) and displacements.ndim == 2:
                displacements = list(displacements)
            rows = args.items("displacements", displacements, "rows (dx, dy, dz) [mm]")
            d = [args.point(f"displacements[{k}]", row) for k, row in enumerate(rows)]
        return Calibration(self._inner.calibrate(
            args.text("law", law), d, args.text("solver", solver),
            args.integer("multistart", multistart, low=1, high=_U32_MAX), args.integer("seed", seed),
            args.flag("projection", projection),
        ))

    def __repr__(self) -> str:
        return f"<talus.Atlas {self.name!r}: {len(self.ligaments)} ligaments, {len(self.contacts)} contacts>"


class Calibration:
    """A calibrated atlas: its 3D targets and per-ligament fits, and (when every fit can be
    used) the planar model that :func:`sweep` solves."""

    __slots__ = ("_inner",)

    def __init__(self, inner: _talus.Calibration):
        self._inner = inner

    @classmethod
    def from_json(cls, path: str | os.PathLike[str]) -> Calibration:
        """A fitted model that ``talus calibrate`` or ``talus run`` wrote (fitted.json)."""
        return cls(_talus.Calibration.from_json(Args("Calibration.from_json").path("path", path)))

    @property
    def params(self) -> pd.DataFrame:
        """The fits, one row per ligament (indexed by name), with fitted.csv's columns: ``A_n``
        [N], ``B``, standard errors ``A_se_n`` and ``B_se``, ``corr_AB``, the start, RMS residual
        [N], points, ``dof``, R², AIC/AICc/BIC, ``status``, ``solver``, iterations, evaluations
        and ``termination``."""
        return _frame(self._inner.fit_columns()).set_index("ligament")

    @property
    def targets(self) -> pd.DataFrame:
        """The 3D targets (targets.csv): per ligament and displacement ``dx_mm``, ``dy_mm``,
        ``dz_mm``, ``strain_3d``, ``force_3d_n``, its sagittal projection ``force_3d_sag_n`` and
        the planar strain ``strain_2d``."""
        return _frame(self._inner.target_columns())

    @property
    def law(self) -> str:
        """The law fitted."""
        return self._inner.law

    @property
    def atlas(self) -> Atlas:
        """The atlas calibrated."""
        return Atlas(self._inner.atlas)

    @property
    def usable(self) -> bool:
        """Whether every fit can be used in statics (see :attr:`unusable_reason`)."""
        return self._inner.usable

    @property
    def unusable_reason(self) -> str | None:
        """Why a fit cannot be used, or None."""
        return self._inner.unusable_reason

    def to_dict(self) -> dict[str, Any]:
        """fitted.json as a dict. Raises :class:`SolverError` if a fit cannot be used."""
        return json.loads(self._inner.fitted_json())

    def to_json(self, path: str | os.PathLike[str]) -> None:
        """Writes what ``talus calibrate --out PATH`` writes: PATH (fitted.json) and beside it,
        named after it, the fits (``.csv``) and the targets (``_targets.csv``) with their
        sidecars. A fit that cannot be used writes the two tables and raises
        :class:`UnusableFitError`."""
        self._inner.write(Args("Calibration.to_json").path("path", path))

    def __repr__(self) -> str:
        state = "usable" if self.usable else "NOT usable"
        return f"<talus.Calibration of {self.atlas.name!r}, law {self.law}, {state}>"


def steps(start: float, stop: float, num: int = 51) -> np.ndarray:
    """``num`` loads from ``start`` to ``stop``, ends included, exactly as the CLI's ``--from
    --to --steps`` makes them (decimal steps come out as the nearest doubles; ``np.linspace``
    can differ in the last bit)."""
    args = Args("steps")
    return _talus.steps(args.number("start", start), args.number("stop", stop), args.integer("num", num))


def output_families() -> pd.DataFrame:
    """The families of outputs a study, a batch or an identification reads, as ``talus study
    --list-outputs`` prints them: ``grammar`` (``SIM.peak_force_n.LIG``,
    ``spatial.CASE.inversion_deg_at.X``…), ``sweeps`` (which model's sweeps it reads) and
    ``meaning`` (with its unit)."""
    return pd.DataFrame(_talus.output_families(), columns=["grammar", "sweeps", "meaning"])


def _loads(args: Args, loads: Any, moments: Any, keyword: str = "loads") -> tuple[np.ndarray, str]:
    """The values of a sweep's loads, from ``loads`` or its old name ``moments``, and the
    keyword they came by (what an error about one of them names)."""
    if loads is not None and moments is not None:
        raise args.invalid("moments", "moments and loads", "give one of loads= and moments= (its old name)")
    values, keyword = (loads, keyword) if loads is not None else (moments, "moments")
    if values is None:
        raise args.invalid("loads", None, "give the loads (or angles=) to sweep")
    return args.numbers(keyword, values), keyword


def _warn_unstable(table: tuple, what: str) -> pd.DataFrame:
    """The DataFrame of a compiled table (see :func:`_frame`), having warned
    (:class:`UnstableEquilibriumWarning`) when it holds unstable equilibria. The column is read
    from the table's NumPy blocks, not the frame: this runs on every sweep."""
    names, _, blocks = table
    frame = _frame(table)
    if "unstable" not in names:
        return frame
    k = names.index("unstable")
    for _, data, positions, mask in blocks:
        at = positions.tolist()  # a list's `in`, not NumPy's (5 us a call)
        if k in at:
            column = data[at.index(k)] if data.ndim == 2 else data
            unstable = column.astype(bool) & ~mask if mask is not None else column.astype(bool)
            if unstable.any():
                first = frame.columns[0]
                at = ", ".join(str(v) for v in frame[first].to_numpy()[unstable].tolist()[:6])
                warnings.warn(
                    f"{what}: {int(unstable.sum())} accepted equilibria are unstable ({first} = {at}); "
                    "outputs read there are refused",
                    UnstableEquilibriumWarning,
                    stacklevel=3,
                )
    return frame


def _planar_load(args: Args, axis: Any, direction: Any, load: Any, point_mm: Any, axial_n: Any) -> tuple:
    """A planar sweep's load keywords, checked, as the compiled sweeps take them."""
    return (args.or_none(args.text, "axis", axis), args.or_none(args.point, "direction", direction),
            args.or_none(args.text, "load", load), args.or_none(args.point, "point_mm", point_mm),
            args.number("axial_n", axial_n))


def sweep(
    calibration: Calibration | str | os.PathLike[str],
    loads: Iterable[float] | np.ndarray | None = None,
    *,
    moments: Iterable[float] | np.ndarray | None = None,
    angles: Iterable[float] | np.ndarray | None = None,
    axis: str | None = None,
    direction: Sequence[float] | None = None,
    load: str | None = None,
    point_mm: Sequence[float] | None = None,
    axial_n: float = 0.0,
) -> pd.DataFrame:
    """Solves the planar statics (Eq. 19) at each load, as ``talus sweep`` does.

    calibration: a :class:`Calibration`, or the path of a fitted.json.
    loads: the values swept, in any order; each branch marches outward from the unloaded joint.
        External moments [N*m] (negative: dorsiflexion) by default, forces [N] along a force
        ``axis``. A contiguous float64 array is read without a copy. ``moments=`` is its old name.
    angles: instead of loads, prescribed angles [deg, plantarflexion positive] (angle control,
        as a joint rig does): the moment that holds each is the result.
    axis: the load swept, in the sagittal plane: ``"plantarflexion"`` (moments, the default),
        ``"anterior-drawer"``, ``"posterior-drawer"``, ``"distraction"`` or ``"compression"``
        (forces on the TCS).
    direction, load: instead of ``axis``, a direction [x, y, z] in the tibial frame (in the
        sagittal plane: z = 0 for a force, x = y = 0 for a moment) and its kind, ``"moment"`` or
        ``"force"``.
    point_mm: where the forces act, in the TCS frame [mm]; default the contacts' centroid.
    axial_n: a constant compression [N] along +y at that point.

    Returns one row per load with the sweep CSV's columns: ``m_ext_nm``, ``theta_deg`` [deg],
    ``px_mm``, ``py_mm``, ``residual`` (|Fx| + |Fy| + |M|), ``accepted`` (residual < 1e-10),
    ``strain_<LIG>``, ``force_<LIG>_n`` [N], ``contact_force_n`` [N],
    ``penetration_<PAIR>_mm``, ``stable``, ``min_eigenvalue``, ``stiffness_nm_per_rad``,
    ``equilibria``, ``method``, ``reason`` (why a load was not accepted), ``iterations``,
    ``evaluations``, ``unstable``, ``fx_n``, ``fy_n`` (the applied force [N]). A load not
    accepted keeps its row, with NaN in the result columns. Warns
    (:class:`UnstableEquilibriumWarning`) when accepted rows are unstable.
    """
    args = Args("sweep")
    if not isinstance(calibration, Calibration):
        calibration = Calibration.from_json(args.path("calibration", calibration))
    if angles is not None:
        if loads is not None or moments is not None:
            raise args.invalid("angles", "angles and loads", "give one of loads= and angles=")
        values, keyword = _loads(args, angles, None, "angles")
    else:
        values, keyword = _loads(args, loads, moments)
    table = _talus.sweep(
        calibration._inner, values, keyword, angles is not None,
        _planar_load(args, axis, direction, load, point_mm, axial_n),
    )
    return _warn_unstable(table, "talus.sweep")


def sweeps(
    calibrations: Sequence[Calibration] | Mapping[str, Calibration],
    loads: Any = None,
    *,
    angles: Any = None,
    axis: str | None = None,
    direction: Sequence[float] | None = None,
    load: str | None = None,
    point_mm: Sequence[float] | None = None,
    axial_n: float = 0.0,
    threads: int | None = None,
) -> pd.DataFrame:
    """Many planar sweeps in one call, in parallel with the GIL released, as one long table:
    what a loop of :func:`sweep` over atlases, perturbations or load sets returns, assembled
    once.

    calibrations: a list of :class:`Calibration` (keyed ``"0"``, ``"1"``, ...) or a dict
        {key: Calibration}.
    loads: one set of values for every calibration, or a list of sets, one per calibration
        (as :func:`sweep`'s ``loads``); or ``angles=`` likewise.
    axis, direction, load, point_mm, axial_n: as :func:`sweep`, for every sweep.
    threads: worker threads (default: one per core).

    Returns :func:`sweep`'s columns after a first column ``key``, the sweeps in the order
    given. Calibrations whose ligaments differ cannot share a table: sweep them apart. Warns
    (:class:`UnstableEquilibriumWarning`) when accepted rows are unstable.
    """
    args = Args("sweeps")
    if isinstance(calibrations, Mapping):
        keys, items = list(calibrations), list(calibrations.values())
    else:
        items = args.items("calibrations", calibrations, "a list or dict of talus.Calibration")
        keys = [str(k) for k in range(len(items))]
    if not items:
        raise args.invalid("calibrations", calibrations, "give at least one calibration to sweep")
    for k, c in enumerate(items):
        if not isinstance(c, Calibration):
            raise TypeError(f"talus.sweeps: argument: `calibrations[{k}]` = {c!r:.80}: expected a talus.Calibration, "
                            f"not {type(c).__name__}")
    if angles is not None and loads is not None:
        raise args.invalid("angles", "angles and loads", "give one of loads= and angles=")
    given, keyword = (angles, "angles") if angles is not None else (loads, "loads")
    if given is None:
        raise args.invalid(keyword, None, "give the loads (or angles) to sweep")
    nested = not isinstance(given, np.ndarray) and isinstance(given, (list, tuple)) and len(given) > 0 and all(
        isinstance(v, (list, tuple, np.ndarray)) for v in given)
    if nested:
        if len(given) != len(items):
            raise args.invalid(keyword, f"{len(given)} sets", f"give one set per calibration ({len(items)})")
        sets = [_loads(args, v, None, f"{keyword}[{k}]")[0] for k, v in enumerate(given)]
    else:
        sets = [_loads(args, given, None, keyword)[0]] * len(items)
    table = _talus.sweeps(
        [c._inner for c in items], sets, [str(k) for k in keys], keyword, angles is not None,
        _planar_load(args, axis, direction, load, point_mm, axial_n), args.or_none(args.integer, "threads", threads),
    )
    frame = _warn_unstable(table, "talus.sweeps")
    # The compiled table keys each row by its item's index: the keys as a categorical, made once.
    frame["key"] = pd.Categorical.from_codes(frame["key"].to_numpy(dtype=np.int64), categories=pd.Index(keys))
    return frame


def spatial_sweep(
    atlas: Atlas | str | os.PathLike[str],
    loads: Iterable[float] | np.ndarray | None = None,
    *,
    moments: Iterable[float] | np.ndarray | None = None,
    axis: str | None = None,
    direction: Sequence[float] | None = None,
    load: str | None = None,
    point_mm: Sequence[float] | None = None,
    plantarflexion_deg: float | None = None,
    axial_n: float = 0.0,
    cut: Sequence[str] = (),
    dof: str = "six",
    law: str = "funk",
) -> pd.DataFrame:
    """Solves the atlas's 3D model in six degrees of freedom at each load, as a ``[[spatial]]``
    sweep of ``talus run`` does: its ligaments as 3D cables at their literature (A, B), its
    contacts as 3D Hertz sphere pairs, no calibration.

    atlas: an :class:`Atlas`, or the path of an atlas TOML.
    loads: the values swept, positive in the axis's sense, in any order: moments [N*m] about a
        moment axis, forces [N] along a force axis; each branch marches outward from the
        unloaded joint. ``moments=`` is its old name.
    axis: ``"plantarflexion"`` (about -z, the default), ``"inversion"`` (about +x for a right
        ankle), ``"internal-rotation"`` (about +y), ``"supination"`` (about the subtalar axis,
        42 deg above the transverse plane and 16 deg medial: inversion, internal rotation and
        plantarflexion at once), or the forces ``"anterior-drawer"`` (+x), ``"posterior-drawer"``,
        ``"medial"``, ``"lateral"``, ``"distraction"`` (-y) and ``"compression"`` (+y).
    direction, load: instead of ``axis``, a direction [x, y, z] in the tibial frame and its kind,
        ``"moment"`` or ``"force"``.
    point_mm: where the forces act, in the TCS frame [mm]; default the contacts' centroid.
    plantarflexion_deg: hold the rotation about the tibial z at this angle [deg] (angle
        control: the other five coordinates free); None leaves it free.
    axial_n: axial compression [N], a force along +y on the TCS at ``point_mm``.
    cut: ligaments removed (``["ATF", "CF"]``).
    dof: ``"six"``, or ``"planar"`` (rotations about x and y and z translation held at zero).
    law: the ligament law, ``"funk"`` (the default), ``"literal"`` or ``"blankevoort"``.

    Returns one row per load with the columns of spatial/NAME.csv: ``prescribed_nm`` (or
    ``prescribed_n`` for forces), the applied load ``m_x_nm, m_y_nm, m_z_nm`` [N*m] and ``f_x_n,
    f_y_n, f_z_n`` [N] (TFS components, the force at its point, with the reaction that holds a
    prescribed angle), the pose ``tx_mm, ty_mm, tz_mm, qw, qx, qy, qz``, the ISB angles
    ``plantarflexion_deg, inversion_deg, internal_rotation_deg``, ``residual`` (|F| + |M|, six
    components), ``accepted`` (residual < 1e-10), per ligament ``length_<LIG>_mm, strain_<LIG>,
    force_<LIG>_n``, ``contact_force_n``, per contact ``force_<PAIR>_n, penetration_<PAIR>_mm``,
    ``stable``, ``min_eigenvalue``, ``method``, ``reason``, ``iterations``, ``evaluations`` and
    ``unstable``. A load not accepted keeps its row, with NaN in the result columns. Warns
    (:class:`UnstableEquilibriumWarning`) when accepted rows are unstable.
    """
    args = Args("spatial_sweep")
    if not isinstance(atlas, Atlas):
        atlas = Atlas.from_toml(args.path("atlas", atlas))
    values, keyword = _loads(args, loads, moments)
    frame = _talus.spatial_sweep(
        atlas._inner,
        values,
        keyword,
        args.or_none(args.text, "axis", axis),
        args.or_none(args.point, "direction", direction),
        args.or_none(args.text, "load", load),
        args.or_none(args.point, "point_mm", point_mm),
        args.or_none(args.number, "plantarflexion_deg", plantarflexion_deg),
        args.number("axial_n", axial_n),
        args.texts("cut", cut),
        args.text("dof", dof),
        args.text("law", law),
    )
    return _warn_unstable(frame, "talus.spatial_sweep")


@dataclass(frozen=True)
class ExperimentRun:
    """What :func:`run_experiment` computed: ``summary`` (a row per simulation: ranges [deg],
    peak contact force [N], accepted steps…), ``ligaments`` (per simulation and ligament: peak
    force [N] and strain), ``sweeps`` (the per-simulation tables, as :func:`sweep` returns
    them), ``fits`` and ``targets`` per calibration (``"base"``, or the name of a simulation
    that modifies the atlas), the load steps not accepted, and ``raw``, summary.json itself;
    for the experiment's ``[[spatial]]`` sweeps, ``spatial`` (their tables, as
    :func:`spatial_sweep` returns them, by sweep name) and ``spatial_raw``
    (spatial/summary.json)."""

    summary: pd.DataFrame
    ligaments: pd.DataFrame
    sweeps: dict[str, pd.DataFrame]
    fits: dict[str, pd.DataFrame]
    targets: dict[str, pd.DataFrame]
    failures: list[str]
    warnings: list[str]
    raw: dict[str, Any] = field(repr=False)
    out: Path | None = None
    spatial: dict[str, pd.DataFrame] = field(default_factory=dict)
    spatial_raw: dict[str, Any] | None = field(default=None, repr=False)

    def figure(self, simulation: str, kind: str = "theta") -> Any:
        """A simulation's curves as a matplotlib Figure, drawn from :attr:`sweeps` (what the
        PNG files of ``talus plot`` show, to restyle or combine): ``kind`` ``"theta"`` (the
        angle [deg] against the moment [N*m], the paper's Figs. 4, 7, 11), ``"strain"`` (each
        ligament's sagittal strain [%], Figs. 5, 8) or ``"force"`` (each ligament's force and
        the contact force [N], Figs. 6, 9, 12). Negative moments and angles are dorsiflexion.
        Loads not accepted are gaps. Needs matplotlib."""
        args = Args("ExperimentRun.figure")
        simulation, kind = args.text("simulation", simulation), args.text("kind", kind)
        if simulation not in self.sweeps:
            raise _invalid("ExperimentRun.figure", "simulation", simulation, f"must be one of {', '.join(self.sweeps)}")
        if kind not in ("theta", "strain", "force"):
            raise _invalid("ExperimentRun.figure", "kind", kind, "must be one of theta, strain, force")
        from matplotlib.figure import Figure

        table = self.sweeps[simulation]
        fig = Figure(figsize=(7, 4.5))
        ax = fig.add_subplot()
        m = table["m_ext_nm"].to_numpy()
        if kind == "theta":
            ax.plot(m, table["theta_deg"].to_numpy(), marker="o", markersize=3, label=simulation)
            ax.set_ylabel("Δθ [deg]   (− dorsiflexion, + plantarflexion)")
        else:
            prefix, suffix, scale = ("strain_", "", 100.0) if kind == "strain" else ("force_", "_n", 1.0)
            if kind == "force":  # under the ligaments: PTT's force in dorsiflexion runs along it
                ax.plot(m, table["contact_force_n"].to_numpy(), "k--", label="contact")
            for column in table.columns:
                if column.startswith(prefix) and column.endswith(suffix) and column != "force_n":
                    name = column[len(prefix):len(column) - len(suffix)] if suffix else column[len(prefix):]
                    ax.plot(m, scale * table[column].to_numpy(), label=name)
            ax.set_ylabel("strain [%]   (negative: slack)" if kind == "strain" else "force [N]")
        ax.set_xlabel("Mₑₓₜ [N·m]   (− dorsiflexion, + plantarflexion)")
        ax.set_title(f"{simulation}: {kind}")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small")
        return fig


def run_experiment(
    path: str | os.PathLike[str] | Experiment,
    out: str | os.PathLike[str] | None = None,
    *,
    figures: bool = True,
    force: bool = False,
    atlas: Atlas | None = None,
) -> ExperimentRun:
    """Runs an experiment file (see ``experiments/paper.toml``) or an :class:`Experiment` built
    in Python (written beside ``out`` as ``OUT.experiment.toml``, or to a temporary folder):
    calibrates its atlas, then every simulation. With ``out``, writes the folder ``talus run --out OUT`` writes (fitted
    models, tables, summary.json, OpenSim models, with ``figures`` the figures and report.md;
    ``force`` replaces another job's files, never a file no talus job wrote). With ``atlas`` (an
    :class:`Atlas`, edited in memory), the experiment runs on it instead of its file's atlas,
    in memory only (``out`` must be None). Load steps that are not accepted are listed in
    ``failures``, not raised."""
    args = Args("run_experiment")
    if isinstance(path, Experiment):  # written where the run reads it, as a file of its own
        out_path = args.or_none(args.path, "out", out)
        experiment_path, holder = path._written(out_path)
        try:
            return run_experiment(experiment_path, out_path, figures=figures, force=force, atlas=atlas)
        finally:
            if holder is not None:
                holder.cleanup()
    if atlas is not None and not isinstance(atlas, Atlas):
        raise TypeError(f"talus.run_experiment: argument: `atlas` = {atlas!r:.80}: expected a talus.Atlas, "
                        f"not {type(atlas).__name__}")
    ran = _talus.run_experiment(
        args.path("path", path), args.or_none(args.path, "out", out), args.flag("figures", figures),
        args.flag("force", force), None if atlas is None else atlas._inner,
    )
    summary = json.loads(ran.summary)
    rows: list[dict[str, Any]] = []
    ligament_rows: list[dict[str, Any]] = []
    for s in summary["simulations"]:
        rows.append({k: v for k, v in s.items() if k != "ligaments"})
        ligament_rows.extend({"simulation": s["name"], **lig} for lig in s["ligaments"])
    return ExperimentRun(
        summary=pd.DataFrame(rows, columns=None if rows else ["name"]).set_index("name"),
        ligaments=pd.DataFrame(ligament_rows),
        sweeps={name: _warn_unstable(cols, f"talus.run_experiment: {name}") for name, cols in ran.simulations},
        fits={label: _frame(f).set_index("ligament") for label, f, _ in ran.calibrations},
        targets={label: _frame(t) for label, _, t in ran.calibrations},
        failures=ran.failures,
        warnings=ran.warnings,
        raw=summary,
        out=None if out is None else Path(out),
        spatial={name: _warn_unstable(cols, f"talus.run_experiment: spatial.{name}") for name, cols in ran.spatial},
        spatial_raw=None if ran.spatial_summary is None else json.loads(ran.spatial_summary),
    )


_METHOD_TABLES = {"one-at-a-time": "oat", "local": "local", "monte-carlo": "monte_carlo", "morris": "morris", "sobol": "sobol"}


@dataclass(frozen=True)
class StudyResult:
    """What :func:`study` computed: ``samples`` (samples.csv: a row per sample with its status,
    message, perturbations ``d:<PARAM>`` and outputs), ``indices`` (the method's table:
    oat.csv, local.csv, monte_carlo.csv, morris.csv or sobol.csv), ``second_order``
    (sobol_s2.csv, or None), ``summary`` (summary.json) and the folder ``out``."""

    samples: pd.DataFrame
    indices: pd.DataFrame
    second_order: pd.DataFrame | None
    summary: dict[str, Any] = field(repr=False)
    out: Path | None = None


@dataclass(frozen=True)
class ShardResult:
    """What one shard of a study computed (``study(..., shard=(k, n))``): ``samples`` (its rows
    of samples.csv), ``shard`` (k, n), its sample range ``first`` .. ``end`` of ``total``, the
    ``failed``, ``partial`` and ``refused`` counts, ``summary`` (shard.json) and the folder ``out``, which
    :func:`merge_shards` joins with the other shards'."""

    samples: pd.DataFrame
    shard: tuple[int, int]
    first: int
    end: int
    total: int
    failed: int
    partial: int
    refused: int
    summary: dict[str, Any] = field(repr=False)
    out: Path


def _progress_bar(progress: Any, unit: str = "sample") -> Any:
    """The callback ``(done, total)`` of a long job: ``progress`` itself if callable, a tqdm bar
    if True and tqdm is installed (silent without it), none if False."""
    if callable(progress):
        return progress
    if not progress:
        return None
    try:
        from tqdm.auto import tqdm
    except ImportError:
        return None
    bar = None

    def update(done: int, total: int) -> None:
        nonlocal bar
        if bar is None:
            bar = tqdm(total=total, initial=done, unit=unit)
        bar.update(done - bar.n)
        if done >= total:
            bar.close()

    return update


def _samples_frame(columns: Any) -> pd.DataFrame:
    """samples.csv's table from the rows the library computed, in memory: index, status,
    message, then each perturbation ``d:PARAMETER`` and output (NaN where unavailable)."""
    names, index, status, message, values = columns
    numbers = np.asarray(values, dtype=float).reshape(len(index), len(names) - 3)
    frame = {names[0]: np.asarray(index, dtype=np.int64), names[1]: status, names[2]: message}
    frame.update({name: numbers[:, j] for j, name in enumerate(names[3:])})
    return pd.DataFrame(frame)


def _study_result(summary: dict[str, Any], folder: Path | None, columns: Any, tables: Any) -> StudyResult:
    by_name = {name: _csv_frame(header, rows) for name, header, rows in tables}
    table = _METHOD_TABLES[summary["analysis"]["method"]]
    return StudyResult(
        samples=_samples_frame(columns),
        indices=by_name[f"{table}.csv"],
        second_order=by_name.get("sobol_s2.csv"),
        summary=summary,
        out=folder,
    )


def _given(v: Any) -> Any:
    """Fields as TOML holds them: TOML has no null, so a field given as None is not given."""
    if isinstance(v, Mapping):
        return {k: _given(x) for k, x in v.items() if x is not None}
    return [_given(x) for x in v] if isinstance(v, (list, tuple)) else v


class _TomlFile:
    """What :class:`Study` and :class:`Experiment` share: the fields of a TOML file (its keys),
    read by the library's schema of that file, so that a field unknown or of the wrong type is
    refused as in the file; :meth:`to_toml` gives the file and :meth:`check` validates it as the
    CLI validates the file. ``_kind`` is the file's kind, ``_relative`` its field holding a path
    (made absolute by :meth:`from_toml`, from the file's folder)."""

    __slots__ = ("_data", "_source")
    _kind = ""
    _relative = ""
    _data: dict[str, Any]
    _source: str

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Any:
        """The object from a dict with the TOML file's keys (an array of tables as a list of dicts)."""
        if not isinstance(data, Mapping):
            raise TypeError(f"talus.{cls.__name__}.from_dict: argument: `data` = {data!r:.80}: expected a dict, "
                            f"not {type(data).__name__}")
        made = cls.__new__(cls)
        made._data, made._source = dict(data), f"talus.{cls.__name__}.from_dict: `data`"
        made._data = made._fields()
        return made

    @classmethod
    def from_toml(cls, path: str | os.PathLike[str]) -> Any:
        """The object a TOML file holds, the path it names made absolute (the file's folder's)."""
        path = Path(Args(f"{cls.__name__}.from_toml").path("path", path))
        try:
            text = path.read_text()
        except OSError as e:
            raise FileError(f"{path}: cannot read: {e.strerror}") from None
        data = json.loads(_talus.file_json(cls._kind, text, os.fspath(path)))
        data[cls._relative] = os.path.normpath((path.parent / data[cls._relative]).absolute())
        return cls.from_dict(data)

    def _fields(self) -> dict[str, Any]:
        """The fields as the library reads them (defaults filled in), or its refusal."""
        bad = _non_finite(self._data, "")
        if bad:
            raise _invalid(type(self).__name__, bad, "non-finite number",
                           f"every number of {'a' if self._kind == 'study' else 'an'} {self._kind} must be finite")
        return json.loads(_talus.file_json(self._kind, self.to_toml(), self._source))

    def to_dict(self) -> dict[str, Any]:
        """The fields, with the TOML file's keys and the library's defaults."""
        return self._fields()

    def to_toml(self) -> str:
        """The TOML file (a field given as None is left to its default)."""
        try:
            text = json.dumps(_given(self._data), default=os.fspath)
        except TypeError as e:
            raise TypeError(f"{self._source}: a field is not a number, text, list or table: {e}") from None
        return _talus.file_toml(self._kind, text, self._source)

    def check(self) -> Any:
        """Validates the file as the CLI validates it (reading what it names); returns it.
        Raises talus's errors, naming the field."""
        _talus.check_file(self._kind, self.to_toml(), os.fspath(Path.cwd() / f"{self._data.get('name', self._kind)}.toml"))
        return self

    def _written(self, out: str | os.PathLike[str] | None) -> tuple[str, tempfile.TemporaryDirectory | None]:
        """Where the file is written for a job to read, as the CLI reads one: beside the folder
        ``out`` as ``OUT.<kind>.toml`` (a rerun or resume finds the same bytes there, and the
        folder's manifest names it), or in a temporary folder."""
        self.check()
        data = self.to_dict()
        data[self._relative] = os.fspath(Path(data[self._relative]).absolute())
        text = type(self).from_dict(data).to_toml()
        holder = None
        if out is None:
            holder = tempfile.TemporaryDirectory(prefix=f"talus-{self._kind}-file-")
            path = Path(holder.name) / f"{data['name']}.toml"
        else:
            path = Path(f"{os.fspath(Path(out))}.{self._kind}.toml")
            if path.exists() and path.read_text() != text:
                raise FileError(f"{path}: holds another {self._kind}: the {self._kind} for {out} is written here; "
                                "choose another out= or move the file")
        path.write_text(text)
        return os.fspath(path), holder

    def __repr__(self) -> str:
        return f"<talus.{type(self).__name__} {self._data.get('name')!r}>"


class Study(_TomlFile):
    """A study built in Python: what a study TOML holds (see ``experiments/sobol.toml``), as its
    keys. ``Study(name=..., experiment=..., method=..., outputs=[...], parameters=[{"pattern":
    "*.tfs.*", "scale": 1.0}], samples=..., seed=..., ...)``, :meth:`from_dict` or
    :meth:`from_toml`; :meth:`check` validates it as ``talus study`` validates its file (the
    experiment read, patterns, outputs, sizes), :meth:`to_toml` gives that file, and
    :func:`study` runs it. A relative ``experiment`` is read from the current folder (from the
    file's folder for :meth:`from_toml`, which makes it absolute)."""

    __slots__ = ()
    _kind = "study"
    _relative = "experiment"

    def __init__(self, name: str, experiment: str | os.PathLike[str], method: str, outputs: Sequence[str],
                 parameters: Sequence[Mapping[str, Any]], **options: Any):
        args = Args("Study")
        data: dict[str, Any] = {
            "name": args.text("name", name),
            "experiment": args.path("experiment", experiment),
            "method": args.text("method", method),
            "outputs": args.texts("outputs", outputs),
            "parameter": [self._parameter(args, k, p) for k, p in enumerate(args.items(
                "parameters", parameters, "a list of {pattern, scale[, group]} tables"))],
        }
        data.update(options)
        self._data, self._source = data, "talus.Study"
        self._fields()  # the library's reading of the fields: unknown or mistyped ones refused

    @staticmethod
    def _parameter(args: Args, k: int, p: Any) -> dict[str, Any]:
        """One ``[[parameter]]`` table: its pattern, scale and optional group, by name."""
        where = f"parameters[{k}]"
        if not isinstance(p, Mapping):
            raise TypeError(f"talus.Study: argument: `{where}` = {p!r:.80}: expected a table "
                            f"{{pattern, scale[, group]}}, not {type(p).__name__}")
        unknown = sorted(set(p) - {"pattern", "scale", "group"})
        if unknown:
            raise args.invalid(where, dict(p), f"has no field {unknown[0]!r}: a parameter has pattern, scale, group")
        table = {"pattern": args.text(f"{where}.pattern", p.get("pattern")),
                 "scale": args.number(f"{where}.scale", p.get("scale"))}
        if p.get("group") is not None:
            table["group"] = args.text(f"{where}.group", p["group"])
        return table

    def __repr__(self) -> str:
        return f"<talus.Study {self._data.get('name')!r}: {self._data.get('method')}>"


class Experiment(_TomlFile):
    """An experiment built in Python: what an experiment TOML holds (see
    ``experiments/paper.toml``), as its keys. ``Experiment(name=..., atlas=..., simulations=[{"name":
    "sim2", "from_nm": -5.0, "to_nm": 5.0, "steps": 51}], spatial=[{"name": "inversion", "axis":
    "inversion", "from_nm": 0.0, "to_nm": 5.0, "steps": 21}], law=..., calibration={...},
    description=...)``, :meth:`from_dict` or :meth:`from_toml`; :meth:`check` validates it as
    ``talus run`` validates its file (the atlas read, the calibration settings, every sweep),
    :meth:`to_toml` gives that file, and :func:`run_experiment` (and a :class:`Study`'s
    ``experiment``) runs it. A relative ``atlas`` is read from the current folder (from the
    file's folder for :meth:`from_toml`, which makes it absolute)."""

    __slots__ = ()
    _kind = "experiment"
    _relative = "atlas"

    def __init__(self, name: str, atlas: str | os.PathLike[str], simulations: Sequence[Mapping[str, Any]] = (),
                 spatial: Sequence[Mapping[str, Any]] = (), **options: Any):
        args = Args("Experiment")
        data: dict[str, Any] = {
            "name": args.text("name", name),
            "atlas": args.path("atlas", atlas),
            "simulation": self._sweeps(args, "simulations", "simulation", simulations),
            "spatial": self._sweeps(args, "spatial", "spatial", spatial),
        }
        data.update(options)
        self._data, self._source = data, "talus.Experiment"
        self._fields()  # the library's reading of the fields: unknown or mistyped ones refused

    @staticmethod
    def _sweeps(args: Args, keyword: str, field: str, tables: Any) -> list[dict[str, Any]]:
        """The ``[[simulation]]`` or ``[[spatial]]`` tables, each read by the library's schema
        on its own, so that a refusal names the keyword and the table's index."""
        sweeps = []
        for k, table in enumerate(args.items(keyword, tables, f"a list of [[{field}]] tables")):
            if not isinstance(table, Mapping):
                raise TypeError(f"talus.Experiment: argument: `{keyword}[{k}]` = {table!r:.80}: expected a "
                                f"[[{field}]] table (a dict), not {type(table).__name__}")
            alone = {"name": "e", "atlas": "atlas.toml", field: [_given(dict(table))]}
            try:
                text = json.dumps(alone, default=os.fspath)
            except TypeError as e:
                raise TypeError(f"talus.Experiment: argument: `{keyword}[{k}]`: a field is not a number, text, "
                                f"list or table: {e}") from None
            _talus.file_toml("experiment", text, f"talus.Experiment: `{keyword}[{k}]`")
            sweeps.append(dict(table))
        return sweeps

    def __repr__(self) -> str:
        n, k = len(self._data.get("simulation", [])), len(self._data.get("spatial", []))
        return f"<talus.Experiment {self._data.get('name')!r}: {n} planar, {k} spatial sweeps>"


def study(
    path: str | os.PathLike[str] | Study,
    *,
    samples: int | None = None,
    seed: int | None = None,
    threads: int | None = None,
    out: str | os.PathLike[str] | None = None,
    resume: bool = False,
    force: bool = False,
    shard: tuple[int, int] | None = None,
    samples_from: str | os.PathLike[str] | None = None,
    export_salib: bool = False,
    figures: bool = False,
    progress: Any = True,
) -> StudyResult | ShardResult:
    """Runs a study file (see ``experiments/sensitivity_oat.toml``), re-running the whole
    pipeline per sample, as ``talus study`` does.

    samples, seed: override the file's Monte Carlo samples, Morris trajectories or Sobol base
        samples, and its seed.
    threads: worker threads (default: all cores); the results do not depend on it.
    out: the output folder (samples.csv streamed as samples finish, summary.json, the method's
        table, figures); default a temporary folder, removed once read.
    resume: complete an interrupted run in ``out`` without recomputing its samples.
    force: replace another job's files in the folder (never a file no talus job wrote).
    shard: ``(k, n)``: compute only shard k of n (1 <= k <= n) into ``out`` and return a
        :class:`ShardResult`; :func:`merge_shards` joins the n folders into the whole study,
        byte for byte what one unsharded run writes.
    samples_from: run a design made elsewhere (SALib's X, as ``np.savetxt`` writes it) instead
        of generating one.
    export_salib: also write ``out/salib/`` (SALib's problem, X, Y and analyze.py).
    figures: also draw the study's figures into ``out/figures/`` (off by default: for a small
        study they cost more than its samples).
    progress: a bar (tqdm, if installed) while samples finish; False for none, or a callable
        ``progress(done, total)``.

    A sample that fails is recorded with its reason and never stops the study. Ctrl-C stops
    it after the samples being evaluated and raises KeyboardInterrupt; with ``out`` they are
    kept and ``resume=True`` computes the rest.
    """
    args = Args("study")
    if isinstance(path, Study):  # written where the study job reads it, as a file of its own
        out_path = args.or_none(args.path, "out", out)
        study_path, holder = path._written(out_path)
        try:
            return study(study_path, samples=samples, seed=seed, threads=threads, out=out_path, resume=resume,
                         force=force, shard=shard, samples_from=samples_from, export_salib=export_salib,
                         figures=figures, progress=progress)
        finally:
            if holder is not None:
                holder.cleanup()
    path = args.path("path", path)
    samples = args.or_none(args.integer, "samples", samples)
    seed = args.or_none(args.integer, "seed", seed)
    threads = args.or_none(args.integer, "threads", threads)
    out = args.or_none(args.path, "out", out)
    resume, force = args.flag("resume", resume), args.flag("force", force)
    export_salib, figures = args.flag("export_salib", export_salib), args.flag("figures", figures)
    samples_from = args.or_none(args.path, "samples_from", samples_from)
    progress = args.progress("progress", progress)
    if shard is not None:
        parts = args.items("shard", shard, "(k, n): shard k of n")
        if len(parts) != 2:
            raise args.invalid("shard", shard, "must be (k, n): shard k of n, 1 <= k <= n")
        shard = (args.integer("shard[0]", parts[0]), args.integer("shard[1]", parts[1]))
        if out is None:
            raise args.invalid("out", None, "a shard is written to a folder for merge_shards: give out=")
    if out is None:
        with tempfile.TemporaryDirectory(prefix="talus-study-") as tmp:
            result = study(path, samples=samples, seed=seed, threads=threads, out=Path(tmp) / "study",
                           samples_from=samples_from, progress=progress)
            assert isinstance(result, StudyResult)
            return StudyResult(result.samples, result.indices, result.second_order, result.summary, None)
    kind, raw, columns, tables = _talus.study(
        path, out, samples, seed, threads, resume, force, shard, samples_from, export_salib, figures,
        _progress_bar(progress),
    )
    summary = json.loads(raw)
    folder = Path(out)
    if kind == "shard":
        return ShardResult(
            samples=_samples_frame(columns),
            shard=(summary["shard"]["index"], summary["shard"]["count"]),
            first=summary["first"],
            end=summary["end"],
            total=summary["total"],
            failed=summary["failed"],
            partial=summary["partial"],
            refused=summary["refused"],
            summary=summary,
            out=folder,
        )
    return _study_result(summary, folder, columns, tables)


def merge_shards(
    shards: Sequence[str | os.PathLike[str]],
    out: str | os.PathLike[str],
    *,
    threads: int | None = None,
    force: bool = False,
    figures: bool = False,
) -> StudyResult:
    """Merges the folders of every shard of one study (``study(..., shard=(k, n))`` or ``talus
    study --shard K/N``, in any order) into ``out``, as ``talus study merge`` does: the files one
    unsharded run writes, byte for byte. Every shard must have finished, with the inputs as they
    are now. ``figures`` also draws the study's figures."""
    args = Args("merge_shards")
    raw, columns, tables = _talus.merge_shards(
        args.paths("shards", shards), args.path("out", out), args.or_none(args.integer, "threads", threads),
        args.flag("force", force), args.flag("figures", figures),
    )
    return _study_result(json.loads(raw), Path(out), columns, tables)


@dataclass(frozen=True)
class IdentifyResult:
    """What :func:`identify` found: ``report`` (the text ``talus identify`` prints: each
    target against the atlas and the identified atlas, the parameters and their shifts, the
    identifiability, what it wrote), ``record`` (identify.json as a dict: the same and more, as
    numbers), ``atlas`` (at the last point: the identified atlas if ``converged``),
    ``atlas_path`` (where it was written, None from a fit that did not converge), ``copy``
    (its copy to the file's ``write_atlas``, if any) and the folder ``out``."""

    report: str = field(repr=False)
    record: dict[str, Any] = field(repr=False)
    atlas: Atlas
    converged: bool
    atlas_path: Path | None
    copy: Path | None
    out: Path


def identify(
    path: str | os.PathLike[str],
    out: str | os.PathLike[str],
    *,
    force: bool = False,
) -> IdentifyResult:
    """Identifies attachment geometry from target outcomes, as ``talus identify`` does (see
    ``experiments/identify_paper.toml``): an outer least-squares fit over named, bounded atlas
    parameters [mm] whose inner loop is the whole pipeline. Writes ``out/identify.json`` and,
    once the fit has converged, the identified atlas. A fit that did not converge is returned
    with ``converged=False`` (no atlas written), not raised."""
    args = Args("identify")
    found = _talus.identify(args.path("path", path), args.path("out", out), args.flag("force", force))
    record = json.loads(found.record)
    return IdentifyResult(
        report=found.report,
        record=record,
        atlas=Atlas(found.atlas),
        converged=bool(record["termination"]["converged"]),
        atlas_path=None if found.atlas_path is None else Path(found.atlas_path),
        copy=None if found.copy is None else Path(found.copy),
        out=Path(out),
    )


def promote(folder: str | os.PathLike[str], to: str | os.PathLike[str], force: bool = False) -> Path:
    """Promotes the atlas an identification wrote into ``folder`` to the atlas file ``to``
    (named after it, its ``[meta.promoted]`` naming the folder), as ``talus promote`` does:
    only from a finished, converged identification whose files and inputs are unchanged. An
    existing ``to`` is replaced only if an earlier promotion wrote it, unless ``force``.
    Returns ``to``."""
    args = Args("promote")
    return Path(_talus.promote(args.path("folder", folder), args.path("to", to), args.flag("force", force)))


@dataclass(frozen=True)
class TradeoffResult:
    """What :func:`tradeoff` found: ``table`` (one row per weight, then per reference atlas:
    headline numbers within 5 %, RMS over the paper's reported values, worst |z| over the
    anatomy, in-vivo signs, Pareto), ``chosen`` (the row the criterion of docs/identify.md picks, or None),
    ``atlases`` (each weight's identified atlas file) and the folder ``out``."""

    table: pd.DataFrame
    chosen: int | None
    atlases: list[Path]
    out: Path


def tradeoff(
    path: str | os.PathLike[str],
    weights: Sequence[float],
    out: str | os.PathLike[str],
    *,
    references: Sequence[str | os.PathLike[str]] = (),
    figures: bool = False,
    force: bool = False,
) -> TradeoffResult:
    """The trade-off between an identification's targets and its ``[anatomy]`` priors, as
    ``talus tradeoff`` does (see ``experiments/identify_plausible.toml``): the identification at
    each weight, each atlas scored beside the ``references``, into ``out`` (the Pareto figure
    only with ``figures=True``)."""
    args = Args("tradeoff")
    front = _talus.tradeoff(
        args.path("path", path), args.numbers("weights", weights).tolist(),
        args.paths("references", references), args.path("out", out), args.flag("figures", figures),
        args.flag("force", force),
    )
    return TradeoffResult(
        table=pd.DataFrame(json.loads(front.points)), chosen=front.chosen, atlases=[Path(a) for a in front.atlases],
        out=Path(out),
    )


def _csv_frame(header: list[str], rows: list[list[str]]) -> pd.DataFrame:
    """A table of text cells as pandas reads the CSV the CLI writes of it (numbers as numbers,
    empty cells as NaN), from memory."""
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(header)
    writer.writerows(rows)
    text.seek(0)
    return pd.read_csv(text)


@dataclass(frozen=True)
class BatchResult:
    """What :func:`batch` computed: ``table`` (batch.csv, a row per subject in file-name order:
    status ``ok``, ``partial`` or ``failed`` with its message, then per ligament A [N], B, RMS
    residual [N] and fit status, and per simulation the ranges [deg] and peak forces [N]),
    ``failed`` and ``partial`` (one text per subject) and the folder ``out``."""

    table: pd.DataFrame
    failed: list[str]
    partial: list[str]
    out: Path


def batch(
    atlases: str | os.PathLike[str],
    out: str | os.PathLike[str],
    *,
    experiment: str | os.PathLike[str] | None = None,
    force: bool = False,
    progress: Any = True,
) -> BatchResult:
    """Calibrates (and, with ``experiment``, sweeps) every atlas of a folder or glob (such as
    ``atlases/subject*.toml``) in parallel, as ``talus batch`` does, into ``out`` (batch.csv
    and per subject its fitted.json and sweeps). A failing subject is reported in its row and
    never stops the batch. progress: a bar (tqdm, if installed) as subjects finish; False for
    none, or a callable ``progress(done, total)``. Ctrl-C stops it after the subjects being
    computed and raises KeyboardInterrupt; nothing is written then."""
    args = Args("batch")
    done = _talus.batch(
        args.path("atlases", atlases), args.or_none(args.path, "experiment", experiment), args.path("out", out),
        args.flag("force", force), _progress_bar(args.progress("progress", progress), "subject"),
    )
    table = _csv_frame(done.header, done.rows)
    return BatchResult(table=table.set_index("subject"), failed=done.failed, partial=done.partial, out=Path(out))


@dataclass(frozen=True)
class Exported:
    """One fitted model exported to OpenSim: the ``source`` fitted.json, the ``planar`` model
    (TCS on a PlanarJoint) and the ``spatial`` (3D) one."""

    source: Path
    planar: Path
    spatial: Path


def export_osim(
    source: str | os.PathLike[str] | Calibration,
    out: str | os.PathLike[str] | None = None,
) -> list[Exported]:
    """Exports a fitted model as OpenSim models, as ``talus export-osim`` does: a fitted.json
    (to ``out``, default the same name with .osim, and ``out``'s stem ``_3d.osim`` beside it),
    or every fitted model of a ``talus run`` folder into the folder ``out``. Units in the
    models: m, N, Pa."""
    if isinstance(source, Calibration):
        raise _invalid("export_osim", "source", "a Calibration",
                       "write it with Calibration.to_json first: a model's provenance names its fitted.json")
    args = Args("export_osim")
    pairs = _talus.export_osim(args.path("source", source), args.or_none(args.path, "out", out))
    return [Exported(Path(s), Path(p), Path(d)) for s, p, d in pairs]


@dataclass(frozen=True)
class ImportedAtlas:
    """An atlas read from an OpenSim model: the ``atlas``, the ``law`` its ligament elements
    carry (``funk``, ``literal``, ``blankevoort`` or None) and the reader's ``notes``."""

    atlas: Atlas
    law: str | None
    notes: list[str]


def import_osim(
    model: str | os.PathLike[str],
    out: str | os.PathLike[str],
    *,
    ligaments: Sequence[str] | None = None,
    tfs_bodies: Sequence[str] = ("TFS",),
    tcs_bodies: Sequence[str] = ("TCS",),
    stiffness: tuple[float, float] | None = None,
    side: str = "",
) -> ImportedAtlas:
    """Reads an atlas from an OpenSim model (.osim, OpenSim 4) and writes it as TOML to
    ``out``, as ``talus import-osim`` does: the ligament elements (in atlas order; default
    every ligament element), attachments and contact spheres in mm in the first TFS body's
    frame at the model's default pose. ``stiffness`` is the literature (A [N], B) of every
    ligament, for elements that carry no talus law; ``side`` is ``left`` or ``right``."""
    args = Args("import_osim")
    names = args.or_none(args.texts, "ligaments", ligaments)
    if names == []:
        raise args.invalid("ligaments", ligaments, "name at least one ligament element, or None for every one")
    tfs, tcs = args.texts("tfs_bodies", tfs_bodies), args.texts("tcs_bodies", tcs_bodies)
    for keyword, bodies in (("tfs_bodies", tfs), ("tcs_bodies", tcs)):
        if not bodies:
            raise args.invalid(keyword, bodies, "name at least one body of the segment")
    pair = args.or_none(args.pair, "stiffness", stiffness)
    if pair is not None and not all(v > 0 for v in pair):
        raise args.invalid("stiffness", pair, "A [N] and B must both be > 0 (the law every ligament is given)")
    imported = _talus.import_osim(
        args.path("model", model), args.path("out", out), names,
        tfs, tcs, pair,
        args.text("side", side),
    )
    return ImportedAtlas(Atlas(imported.atlas), imported.law, imported.notes)


@dataclass(frozen=True)
class FigureFile:
    """A figure of a results folder: ``figures/<stem>.svg`` and ``.png`` (a 6-DOF sweep's under
    ``spatial/figures/``), the ``paper`` figure it stands for (if any) and its ``caption``."""

    stem: str
    paper: str
    caption: str
    svg: Path
    png: Path


def report(
    results: str | os.PathLike[str],
    *,
    measured: str | os.PathLike[str] | None = None,
    simulation: str | None = None,
) -> list[FigureFile]:
    """Redraws the figures and report.md of a ``talus run`` folder from its files (checked
    against its manifest first), as ``talus plot`` does. With ``measured`` (a CSV: ``m_ext_nm``
    [N*m], then any of ``theta_deg`` [deg], ``force_<LIG>_n`` [N], ``contact_force_n`` [N]),
    the measurements are drawn beside ``simulation`` (default: the one whose loads hold most of
    them) and kept in the folder as measured.csv."""
    args = Args("report")
    figures = _talus.plot(
        args.path("results", results), args.or_none(args.path, "measured", measured),
        args.or_none(args.text, "simulation", simulation),
    )
    return [FigureFile(Path(path).name, paper, caption, Path(f"{path}.svg"), Path(f"{path}.png"))
            for path, paper, caption in figures]


plot = report


def selftest(suite: str = "nist", *, dir: str | os.PathLike[str] | None = None) -> tuple[str, list[str]]:
    """Certifies the least-squares solver, as ``talus selftest`` does: ``"nist"`` (the 27 NIST
    StRD datasets from both starts; ``dir`` holds other copies of their .dat files) or
    ``"mgh"`` (the Moré–Garbow–Hillstrom problems). Returns the table's text and the runs that
    missed their thresholds (empty when all pass)."""
    args = Args("selftest")
    return _talus.selftest(args.text("suite", suite), args.or_none(args.path, "dir", dir))


@dataclass(frozen=True)
class Parameter:
    """A fitted parameter, as lmfit's: ``value``, ``stderr`` (None when the data do not
    determine it) and ``correl`` (its correlation with each other parameter)."""

    name: str
    value: float
    stderr: float | None
    correl: dict[str, float]


@dataclass(frozen=True)
class LawFit:
    """A ligament law fitted to tensile-test points, in the style of lmfit's ``MinimizerResult``:
    ``params`` (name → :class:`Parameter`), ``covar`` and ``correl`` (matrices over
    ``var_names``, None when not estimable), ``chisqr`` (the RSS, weighted by 1/sigma when
    sigma is given), ``redchi``, ``aic``, ``bic``, ``r_squared``, ``ndata``, ``nvarys``,
    ``nfree``, ``nfev``, ``success`` and ``message`` (the solver's termination), ``status``
    (``determined``…), and :meth:`report`, the text ``talus fit-law`` prints."""

    law: str
    params: dict[str, Parameter]
    var_names: list[str]
    covar: np.ndarray | None
    correl: np.ndarray | None
    chisqr: float
    redchi: float | None
    aic: float | None
    bic: float | None
    r_squared: float | None
    ndata: int
    nvarys: int
    nfree: int
    nfev: int
    success: bool
    message: str
    status: str
    raw: dict[str, Any] = field(repr=False)
    _text: str = field(repr=False, default="")

    @property
    def best_values(self) -> dict[str, float]:
        """Parameter values by name."""
        return {k: p.value for k, p in self.params.items()}

    def eval(self, strain: Iterable[float] | np.ndarray) -> np.ndarray:
        """The fitted law's force [N] at each strain (a fraction)."""
        return _talus.law_force(self.law, self.params["A"].value, self.params["B"].value,
                                Args("LawFit.eval").numbers("strain", strain))

    def report(self) -> str:
        """The report ``talus fit-law`` prints: values, standard errors, correlation, RSS,
        R², AIC/BIC and the termination."""
        return self._text

    fit_report = report


def fit_law(
    strain: Iterable[float] | np.ndarray,
    force: Iterable[float] | np.ndarray,
    sigma: Iterable[float] | np.ndarray | None = None,
    law: str = "funk",
    *,
    start: tuple[float, float] | None = None,
    absolute_sigma: bool = False,
    solver: str = "lm",
    multistart: int = 1,
    seed: int = 0,
    projection: bool = True,
    name: str = "data",
) -> LawFit:
    """Fits a ligament law to tensile-test points, as ``talus fit-law`` does.

    strain: strains (fractions: 0.01 = 1 %); force: forces [N]; sigma: the standard deviation
        of each force [N] (residuals weighted by 1/sigma), or None.
    law: ``"funk"`` (F = A(exp(B eps) - 1)), ``"literal"`` or ``"blankevoort"`` (A = k [N],
        B = eps_l).
    start: (A, B) to start from (default: read off the data).
    absolute_sigma: take sigma as known: covariance (JᵀWJ)⁻¹, not scaled by the residual
        variance (as ``scipy.optimize.curve_fit``'s keyword of that name).
    multistart, seed: starts of a seeded Latin hypercube; projection: LM on B with A
        eliminated (False: on (A, B), as MINPACK's lmder).
    """
    args = Args("fit_law")
    strains, forces = args.numbers("strain", strain), args.numbers("force", force)
    sigmas = args.or_none(args.numbers, "sigma", sigma)
    if len(strains) == 0:
        raise args.invalid("strain", strain, "needs at least one point")
    for keyword, given in (("force", forces), ("sigma", sigmas)):
        if given is not None and len(given) != len(strains):
            raise args.invalid(keyword, f"{len(given)} values", f"needs one per strain ({len(strains)})")
    raw_json, text = _talus.fit_law(
        strains, forces, sigmas,
        args.text("law", law), args.or_none(args.pair, "start", start), args.flag("absolute_sigma", absolute_sigma),
        args.text("solver", solver), args.integer("multistart", multistart, low=1, high=_U32_MAX),
        args.integer("seed", seed), args.flag("projection", projection), args.text("name", name),
    )
    raw = json.loads(raw_json)
    fit = raw["fit"]
    st = fit["statistics"]
    names = list(fit["parameters"])
    unc = st["uncertainty"]
    estimable = unc["state"] == "estimable"
    covar = np.array(unc["covariance"]) if estimable else None
    correl = np.array(unc["correlation"]) if estimable else None
    stderr = unc["std_errors"] if estimable else [None] * len(names)
    values = {"A": fit["A_n"], "B": fit["B"]}
    def correlations(i: int) -> dict[str, float]:
        if correl is None:
            return {}
        return {m: float(correl[i, j]) for j, m in enumerate(names) if j != i}

    params = {n: Parameter(n, values[n], stderr[i], correlations(i)) for i, n in enumerate(names)}
    return LawFit(
        law=raw["law"],
        params=params,
        var_names=names,
        covar=covar,
        correl=correl,
        chisqr=st["rss"],
        redchi=st["rss"] / st["dof"] if st["dof"] > 0 else None,
        aic=st.get("aic"),
        bic=st.get("bic"),
        r_squared=st.get("r_squared"),
        ndata=st["n"],
        nvarys=st["p"],
        nfree=st["dof"],
        nfev=fit["evaluations"],
        success=bool(fit["termination"]["converged"]) and fit["status"] not in ("not-converged", "non-physical"),
        message=fit["termination"]["text"],
        status=fit["status"],
        raw=raw,
        _text=text,
    )
