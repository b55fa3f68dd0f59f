"""The exceptions talus raises. Each carries the library's message (with its causes) and,
where the error has them, the attributes ``path``, ``entry``, ``field``, ``value`` and
``reason`` (None otherwise)."""

from __future__ import annotations


class TalusError(Exception):
    """Base class of every error talus raises."""

    path: str | None = None
    entry: str | None = None
    field: str | None = None
    value: str | None = None
    reason: str | None = None


class InvalidValueError(TalusError, ValueError):
    """A value outside its admissible range: in a file (``path``, ``entry``, ``field``,
    ``value``, ``reason``) or given to a function (``path`` is then ``talus.<function>``)."""


class ParseError(TalusError, ValueError):
    """A file (or dict) that is not a valid atlas, experiment, study or fitted model."""


class FileError(TalusError, OSError):
    """A file or folder that cannot be read or written, or used as asked."""


class UnusableFitError(TalusError):
    """A ligament's fit that cannot be used for statics (not converged, non-physical)."""


class SolverError(TalusError, RuntimeError):
    """A computation that failed: a solver that could not run, a non-finite result."""


class UnstableEquilibriumWarning(UserWarning):
    """A returned table holds accepted equilibria that are unstable (the ``unstable`` column):
    a joint under that load would not stay there. Outputs read at such a step are refused."""


__all__ = [
    "TalusError",
    "InvalidValueError",
    "ParseError",
    "FileError",
    "UnusableFitError",
    "SolverError",
    "UnstableEquilibriumWarning",
]
