"""One place that turns user input into validated float matrices and numbers.

Public so that applications built on :mod:`sampledata` (such as ``traffic``)
validate their input with the same messages and error types.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import DimensionError, InvalidValueError

__all__ = ["as_matrix", "as_real_array", "as_positive", "sym"]


def as_matrix(
    x: ArrayLike,
    name: str,
    *,
    rows: int | None = None,
    cols: int | None = None,
    square: bool = False,
    context: str = "",
) -> NDArray[np.float64]:
    """Return `x` as a finite, read-only 2-D float array, or raise naming `name`.

    A scalar becomes a 1 x 1 matrix and a 1-D array a single row, as in
    python-control's ``_ssmatrix``.
    """
    arr = as_real_array(x, name)
    if arr.ndim == 0:
        arr = arr.reshape(1, 1)
    elif arr.ndim == 1:
        arr = arr.reshape(1, -1)
    elif arr.ndim != 2:
        raise DimensionError(f"{name} must be 2-D; got an array of shape {arr.shape}")
    want = (rows if rows is not None else "*", cols if cols is not None else "*")
    tail = f" {context}" if context else ""
    if square and arr.shape[0] != arr.shape[1]:
        raise DimensionError(f"{name} has shape {arr.shape}; expected a square matrix{tail}")
    if (rows is not None and arr.shape[0] != rows) or (cols is not None and arr.shape[1] != cols):
        raise DimensionError(f"{name} has shape {arr.shape}; expected ({want[0]}, {want[1]}){tail}")
    if not np.all(np.isfinite(arr)):
        raise InvalidValueError(f"{name} contains NaN or inf")
    arr.setflags(write=False)
    return arr


def as_real_array(x: ArrayLike, name: str) -> NDArray[np.float64]:
    """Return `x` as a float array (a copy), or raise naming `name`.

    Only integer and real floating dtypes are accepted: complex input would
    lose its imaginary part and booleans or objects are not numbers here.
    """
    if x is None:
        raise InvalidValueError(f"{name} is required; got None")
    try:
        raw = np.asarray(x)
    except (TypeError, ValueError) as exc:  # ragged nested sequences
        raise InvalidValueError(f"{name} must be a real numeric array; got {type(x).__name__}") from exc
    if raw.dtype.kind not in "iuf":
        what = {"c": "complex", "b": "boolean", "O": "object", "U": "string", "S": "bytes"}.get(raw.dtype.kind,
                                                                                           str(raw.dtype))
        raise InvalidValueError(f"{name} must be a real numeric array; got {what} values (dtype {raw.dtype})")
    return np.array(raw, dtype=float)


def as_positive(x: float, name: str, *, allow_inf: bool = False, allow_zero: bool = False) -> float:
    """Return `x` as a float > 0 (or >= 0), or raise naming `name`."""
    raw = np.asarray(x) if not isinstance(x, (list, tuple, dict, set)) else None
    if raw is None or raw.ndim != 0 or raw.dtype.kind not in "iuf":
        raise InvalidValueError(f"{name} must be a real number; got {x!r}")
    val = float(raw)
    if math.isnan(val) or (math.isinf(val) and not allow_inf):
        raise InvalidValueError(f"{name} must be finite; got {val}")
    if val < 0 or (val == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise InvalidValueError(f"{name} must be {bound}; got {val}")
    return val


def sym(m: NDArray[np.float64]) -> NDArray[np.float64]:
    """Symmetric part of a square matrix."""
    return (m + m.T) / 2
