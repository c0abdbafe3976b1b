"""LMI certificates; :mod:`sampledata.lmi.solve` alone talks to the solver.

The public names are each module's ``__all__``, gathered here and re-exported
by :mod:`sampledata`.
"""

from . import delay, hinf, krasovskii, lifted, limit, synthesis

_MODULES = (krasovskii, limit, delay, lifted, hinf, synthesis)
globals().update({name: getattr(module, name) for module in _MODULES for name in module.__all__})
__all__ = [name for module in _MODULES for name in module.__all__]
