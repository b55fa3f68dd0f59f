"""The one argument layer of talus's Python functions: each public function converts every
argument here, before the compiled module sees it. A wrong type raises TypeError, a value out of
range :class:`InvalidValueError` (a ValueError); both name the function, the keyword and the
value. bool is not a number, complex is refused, integers beyond the range say so, strings are
not sequences of numbers, and iterators (generators) are read once."""

from __future__ import annotations

import math
import numbers as _numbers
import os
from collections.abc import Iterable, Mapping
from typing import Any, Callable, TypeVar

import numpy as np

from ._errors import InvalidValueError

T = TypeVar("T")

#: The largest integer the compiled module takes for a count, a seed or a step number (u64).
U64_MAX = 2**64 - 1


def _show(value: Any) -> str:
    """The value as an error names it, as the library prints numbers (NaN, inf): its repr, cut
    to 80 characters."""
    if isinstance(value, (float, np.floating)) and not math.isfinite(value):
        return "NaN" if math.isnan(value) else ("inf" if value > 0 else "-inf")
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def invalid(function: str, keyword: str, value: Any, reason: str) -> InvalidValueError:
    """talus's refusal of an argument's value."""
    e = InvalidValueError(f"talus.{function}: argument: `{keyword}` = {_show(value)}: {reason}")
    e.path, e.entry, e.field, e.value, e.reason = f"talus.{function}", "argument", keyword, repr(value), reason
    return e


def wrong_type(function: str, keyword: str, value: Any, expected: str) -> TypeError:
    """The refusal of an argument's type."""
    return TypeError(
        f"talus.{function}: argument: `{keyword}` = {_show(value)}: expected {expected}, not {type(value).__name__}"
    )


class Args:
    """The converters of one function's arguments, each naming the function and the keyword."""

    __slots__ = ("function",)

    def __init__(self, function: str):
        self.function = function

    def invalid(self, keyword: str, value: Any, reason: str) -> InvalidValueError:
        return invalid(self.function, keyword, value, reason)

    def _type(self, keyword: str, value: Any, expected: str) -> TypeError:
        return wrong_type(self.function, keyword, value, expected)

    def number(self, keyword: str, value: Any, *, finite: bool = True) -> float:
        """A real number (int, float, NumPy's): not bool, complex or text; finite unless asked."""
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, _numbers.Real):
            kind = "a real number (complex numbers are refused)" if isinstance(value, _numbers.Complex) else "a number"
            raise self._type(keyword, value, kind)
        try:
            v = float(value)
        except OverflowError:
            raise self.invalid(keyword, value, "is beyond the range of a double (about 1.8e308)") from None
        if finite and not math.isfinite(v):
            raise self.invalid(keyword, value, "must be finite")
        return v

    def integer(self, keyword: str, value: Any, *, low: int = 0, high: int = U64_MAX) -> int:
        """A whole number in [low, high]: int or NumPy's integer, not bool or float."""
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, _numbers.Integral):
            raise self._type(keyword, value, "a whole number (int)")
        v = int(value)
        if v < low or v > high:
            top = "2**64 - 1" if high == U64_MAX else str(high)
            raise self.invalid(keyword, value, f"must be a whole number from {low} to {top}")
        return v

    def flag(self, keyword: str, value: Any) -> bool:
        """True or False (NumPy's bool too); not 0, 1 or text."""
        if not isinstance(value, (bool, np.bool_)):
            raise self._type(keyword, value, "True or False")
        return bool(value)

    def text(self, keyword: str, value: Any) -> str:
        """A string."""
        if not isinstance(value, str):
            raise self._type(keyword, value, "a string")
        if "\0" in value:
            raise self.invalid(keyword, value, "holds a NUL character")
        return value

    def path(self, keyword: str, value: Any) -> str:
        """A path (str or os.PathLike of str), as the compiled module takes it."""
        if not isinstance(value, (str, os.PathLike)):
            raise self._type(keyword, value, "a path (str or os.PathLike)")
        text = os.fspath(value)
        if not isinstance(text, str):
            raise self._type(keyword, value, "a path of text (str), not bytes")
        if text == "":
            raise self.invalid(keyword, value, "is empty: name a file or folder")
        if "\0" in text:
            raise self.invalid(keyword, value, "holds a NUL character")
        return text

    def items(self, keyword: str, value: Any, what: str) -> list[Any]:
        """The items of a list, tuple or iterator (read once); not a string, a dict or a set."""
        if isinstance(value, (str, bytes, Mapping)) or isinstance(value, (set, frozenset)):
            raise self._type(keyword, value, what)
        if isinstance(value, (list, tuple)):
            return list(value)
        if isinstance(value, np.ndarray):
            return value.tolist()
        if isinstance(value, Iterable):
            return list(value)
        raise self._type(keyword, value, what)

    def numbers(self, keyword: str, value: Any, *, finite: bool = True) -> np.ndarray:
        """A one-dimensional float64 array (a contiguous float64 array is passed without a
        copy): from an array of reals or a sequence or iterator of numbers."""
        if isinstance(value, np.ndarray):
            if value.dtype.kind in "iuf":
                array = np.ascontiguousarray(value, dtype=np.float64)
                if array.ndim != 1:
                    raise self.invalid(keyword, f"an array of shape {array.shape}", "must be one-dimensional")
                if finite and not np.isfinite(array).all():
                    k = int(np.flatnonzero(~np.isfinite(array))[0])
                    raise self.invalid(f"{keyword}[{k}]", array[k], "must be finite")
                return array
            if value.dtype.kind in "bcSUV":
                raise self._type(keyword, value, f"an array of real numbers, not of dtype {value.dtype}")
        items = self.items(keyword, value, "a sequence of numbers")
        out = np.empty(len(items), dtype=np.float64)
        for k, item in enumerate(items):
            if isinstance(item, (list, tuple, np.ndarray)):
                raise self.invalid(keyword, value, "must be one-dimensional: a sequence of numbers")
            out[k] = self.number(f"{keyword}[{k}]", item, finite=finite)
        return out

    def point(self, keyword: str, value: Any) -> list[float]:
        """Three numbers [x, y, z]."""
        items = self.items(keyword, value, "a sequence of three numbers [x, y, z]")
        if len(items) != 3:
            raise self.invalid(keyword, value, "must be three numbers [x, y, z]")
        return [self.number(f"{keyword}[{k}]", v) for k, v in enumerate(items)]

    def pair(self, keyword: str, value: Any) -> tuple[float, float]:
        """Two numbers (A, B)."""
        items = self.items(keyword, value, "a pair of numbers (A, B)")
        if len(items) != 2:
            raise self.invalid(keyword, value, "must be two numbers (A, B)")
        a, b = (self.number(f"{keyword}[{k}]", v) for k, v in enumerate(items))
        return a, b

    def texts(self, keyword: str, value: Any) -> list[str]:
        """A list of strings from a sequence or iterator (a lone string is refused: it would be
        read as its characters)."""
        items = self.items(keyword, value, "a list of strings")
        return [self.text(f"{keyword}[{k}]", v) for k, v in enumerate(items)]

    def paths(self, keyword: str, value: Any) -> list[str]:
        """A list of paths from a sequence or iterator (a lone path is refused)."""
        if isinstance(value, os.PathLike):
            raise self._type(keyword, value, "a list of paths")
        items = self.items(keyword, value, "a list of paths")
        return [self.path(f"{keyword}[{k}]", v) for k, v in enumerate(items)]

    def mapping(self, keyword: str, value: Any) -> dict[str, float]:
        """A mapping of parameter paths (strings) to numbers."""
        if not isinstance(value, Mapping):
            raise self._type(keyword, value, "a mapping of parameter paths to numbers")
        # Finiteness is the library's to check: it names the parameter path itself.
        return {
            self.text(f"{keyword} key", k): self.number(f"{keyword}[{k!r}]", v, finite=False)
            for k, v in value.items()
        }

    def or_none(self, convert: Callable[[str, Any], T], keyword: str, value: Any) -> T | None:
        """None, or the value converted by `convert` (one of the methods above)."""
        return None if value is None else convert(keyword, value)

    def progress(self, keyword: str, value: Any) -> bool | Callable[[int, int], None]:
        """True, False or a callable ``progress(done, total)``."""
        if callable(value):
            return value
        return self.flag(keyword, value)
