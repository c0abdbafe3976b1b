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
