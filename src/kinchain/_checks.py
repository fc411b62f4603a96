"""Input validation shared by every module: shapes, types, finite values, options.

Every public function validates its inputs through these helpers so that error
messages have one shape: they name the parameter as the signature spells it,
say what was expected and what was given. See docs/design.md#errors-and-warnings.
"""

from __future__ import annotations

import numbers
from typing import Iterable

import numpy as np

__all__ = [
    "as_batch",
    "as_float_array",
    "check_choice",
    "check_finite",
    "check_positive",
    "to_radians",
    "writable",
]


def as_float_array(x, name: str) -> np.ndarray:
    """Return `x` as a new-or-shared float64 array; raise TypeError for non-numeric input."""
    if isinstance(x, np.ndarray) and x.dtype == np.float64:
        return x
    if isinstance(x, (str, bytes)) or x is None:
        raise TypeError(f"`{name}` must be array_like of numbers; got {type(x).__name__}.")
    try:
        arr = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(
            f"`{name}` must be array_like of numbers; got {type(x).__name__} ({exc})."
        ) from None
    return arr


def as_batch(x, name: str, tail: tuple[int, ...]) -> np.ndarray:
    """Return `x` as float64 with trailing shape `tail` and any leading batch shape.

    >>> as_batch([1, 2, 3], "p", (3,)).shape
    (3,)
    >>> as_batch([1, 2], "p", (3,))
    Traceback (most recent call last):
    ...
    ValueError: `p` must have shape (..., 3); got (2,).
    """
    arr = as_float_array(x, name)
    k = len(tail)
    if arr.ndim < k or arr.shape[arr.ndim - k:] != tail:
        want = ", ".join(["..."] + [str(t) for t in tail])
        raise ValueError(f"`{name}` must have shape ({want}); got {arr.shape}.")
    return arr


def check_finite(arr: np.ndarray, name: str) -> np.ndarray:
    """Raise ValueError if `arr` holds NaN or inf."""
    if not np.all(np.isfinite(arr)):
        bad = int(np.size(arr) - np.count_nonzero(np.isfinite(arr)))
        raise ValueError(f"`{name}` must be finite; got {bad} NaN or inf value(s).")
    return arr


def check_choice(value, name: str, choices: Iterable) -> object:
    """Raise ValueError unless `value` is one of `choices` (message lists them)."""
    choices = tuple(choices)
    if value not in choices:
        listed = " or ".join(", ".join(repr(c) for c in choices).rsplit(", ", 1))
        raise ValueError(f"`{name}` must be {listed}; got {value!r}.")
    return value


def check_positive(value, name: str, *, strict: bool = True) -> float:
    """Return `value` as float; raise unless it is a (strictly) positive real number."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"`{name}` must be a real number; got {type(value).__name__}.")
    v = float(value)
    if not np.isfinite(v) or v < 0 or (strict and v == 0):
        want = "> 0" if strict else ">= 0"
        raise ValueError(f"`{name}` must be finite and {want}; got {value!r}.")
    return v


def to_radians(angle: np.ndarray, degrees: bool) -> np.ndarray:
    """Convert to radians when `degrees` is true (returns a new array either way)."""
    if not isinstance(degrees, (bool, np.bool_)):
        raise TypeError(f"`degrees` must be True or False; got {type(degrees).__name__}.")
    return np.deg2rad(angle) if degrees else np.array(angle, dtype=np.float64, copy=True)


def writable(arr: np.ndarray) -> np.ndarray:
    """`arr` itself when writeable, else a copy: the kernels' one compiled signature takes writeable arrays.

    The robot's frozen arrays (qlim, vlim, configs, ...) and ``np.broadcast_to`` views are read-only; Numba
    compiles a second machine-code variant of a kernel for a read-only argument (seconds, on a first call),
    so array boundaries into the kernels normalise with this once.

    Examples
    --------
    >>> a = np.zeros(3); a.setflags(write=False)
    >>> writable(a).flags.writeable, writable(a) is a
    (True, False)
    >>> b = np.zeros(3); writable(b) is b
    True
    """
    return arr if arr.flags.writeable else arr.copy()
