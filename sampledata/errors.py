"""Exceptions raised for bad input; infeasibility is a result, never an exception."""

__all__ = [
    "SampledDataError",
    "DimensionError",
    "InvalidValueError",
    "InvalidTypeError",
    "MapOverflowError",
    "TimeDomainError",
    "UnstableLoopError",
    "MissingDataError",
    "IllConditionedError",
    "UnknownFormError",
    "HoldLimitWarning",
]


class SampledDataError(Exception):
    """Base class of every error raised by :mod:`sampledata`."""


class DimensionError(SampledDataError, ValueError):
    """An array has the wrong number of dimensions or the wrong shape."""


class InvalidValueError(SampledDataError, ValueError):
    """A value is NaN, infinite, or outside its admissible range."""


class InvalidTypeError(InvalidValueError, TypeError):
    """An argument has the wrong type (a ``TypeError`` too, for code that catches that)."""


class MapOverflowError(InvalidValueError):
    """A hold is so long against the loop's time scale that its lifted map overflows in floating point."""


class TimeDomainError(SampledDataError, ValueError):
    """A plant is discrete-time where a continuous-time plant is required."""


class UnstableLoopError(SampledDataError, ValueError):
    """The continuous closed loop ``A + A1`` is not Hurwitz where it must be."""


class MissingDataError(SampledDataError, ValueError):
    """An analysis needs data (such as ``B`` and ``K``) that the system lacks."""


class IllConditionedError(SampledDataError, ArithmeticError):
    """A computation could not be carried out accurately in floating point (its residual says so)."""


class UnknownFormError(InvalidValueError, KeyError):
    """A certificate form name that no module registered (:class:`~sampledata.Form`)."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


class HoldLimitWarning(UserWarning):
    """A hold limit took a special value (0 or inf) for a reason worth knowing."""


def warn(message: str, category: type[Warning]) -> None:
    """``warnings.warn`` attributed to the first frame outside this package: the user's call.

    A fixed ``stacklevel`` would point into the package whenever a call is
    wrapped (every public function runs inside :func:`~sampledata.one_blas_thread`).
    """
    import os
    import sys
    import warnings

    here = os.path.dirname(os.path.abspath(__file__))
    level = 1  # this frame
    frame = sys._getframe(0)
    while frame is not None and os.path.abspath(frame.f_code.co_filename).startswith(here):
        frame, level = frame.f_back, level + 1  # type: ignore[assignment]
    warnings.warn(message, category, stacklevel=level)
