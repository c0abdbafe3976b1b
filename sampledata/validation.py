"""One place that turns user input into validated float matrices and numbers.

Public so that applications built on :mod:`sampledata` (such as ``traffic``)
validate their input with the same messages and error types.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import DimensionError, InvalidValueError

__all__ = ["as_matrix", "as_real_array", "as_positive", "as_count", "sym"]


def as_matrix(
    x: ArrayLike,
    name: str,
    *,
    rows: int | None = None,
    cols: int | None = None,
    square: bool = False,
    context: str = "",
) -> NDArray[np.float64]:
    """Validate a matrix argument, naming it in every error.

    A scalar becomes a 1 x 1 matrix and a 1-D array a single row, as in
    python-control's ``_ssmatrix``.

    Parameters
    ----------
    x : array_like
        The user's input.
    name : str
        The argument's name, for the messages.
    rows, cols : int, optional
        Required shape.
    square : bool, optional
        Require a square matrix.
    context : str, optional
        Appended to shape errors (what the shape must match).

    Returns
    -------
    ndarray
        A finite, read-only 2-D float array.

    Raises
    ------
    DimensionError
        For a wrong number of dimensions or a wrong shape.
    InvalidValueError
        For non-real, NaN or infinite entries.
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
    """Validate a real array argument, naming it in every error.

    Only integer and real floating dtypes are accepted: complex input would
    lose its imaginary part and booleans or objects are not numbers here.

    Parameters
    ----------
    x : array_like
    name : str
        The argument's name, for the messages.

    Returns
    -------
    ndarray
        A float copy of `x`.

    Raises
    ------
    InvalidValueError
        For None or non-real input.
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
    """Validate a positive number, naming it in every error.

    Parameters
    ----------
    x : float
    name : str
        The argument's name, for the messages.
    allow_inf : bool, optional
        Accept ``inf``.
    allow_zero : bool, optional
        Accept 0.

    Returns
    -------
    float

    Raises
    ------
    InvalidValueError
        For a non-real, NaN, infinite (unless allowed) or too small value.
    """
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


def as_count(x: int, name: str, least: int = 0) -> int:
    """Validate a count (an integer, not a bool), naming it in every error.

    Parameters
    ----------
    x : int
    name : str
        The argument's name, for the messages.
    least : int, optional
        The smallest count allowed.

    Returns
    -------
    int

    Raises
    ------
    InvalidValueError
        For anything but an integer of at least `least`.
    """
    if isinstance(x, (bool, np.bool_)) or not isinstance(x, (int, np.integer)) or x < least:
        raise InvalidValueError(f"{name} must be an integer >= {least}; got {x!r}")
    return int(x)


def sym(m: NDArray[np.float64]) -> NDArray[np.float64]:
    """The symmetric part of a square matrix.

    Parameters
    ----------
    m : ndarray, shape (n, n)

    Returns
    -------
    ndarray
        ``(m + m^T) / 2``.
    """
    return (m + m.T) / 2
