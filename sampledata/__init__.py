"""Zero-order-hold sampled-data systems: how long may a feedback be held?

* :mod:`~sampledata.system`: :class:`SampledDataSystem` (``x' = A x + A1 x(t_k)``) and its lifted maps;
* :mod:`~sampledata.digital`: :class:`DigitalLoop`, a discrete (dynamic) controller held on a continuous plant;
* :mod:`~sampledata.exact`: exact periodic analysis (spectral radius, stability map, the limit, with reaction delay);
* :mod:`~sampledata.lyapunov`: Props. 1, 3 and 5 of Li, Dong and Wu (Lyapunov bounds);
* :mod:`~sampledata.lmi`: verified certificates for every (aperiodic) hold up to a length: Prop. 2
  (Fridman's LK LMIs), its sound reaction-delay forms, Prop. 4 (H-infinity), the lifted maps, and
  synthesis (H2, Cor. 1); :mod:`sampledata.lmi.solve` alone calls the solver;
* :mod:`~sampledata.design`: design for a hold: the sampled-data LQ regulator (``lqrd``), the exact held
  cost, the cheapest gain certified for every hold up to a length;
* :mod:`~sampledata.search`: the one grid search behind every certified hold limit;
* :mod:`~sampledata.scaling`: the normalised loop that makes answers unit- and coordinate-free;
* :mod:`~sampledata.results`, :mod:`~sampledata.errors`, :mod:`~sampledata.validation`.

The public names are the ``__all__`` of those modules, gathered here.
"""

from . import design, digital, errors, exact, lmi, lyapunov, results, scaling, search, system, validation

_MODULES = (system, digital, exact, lyapunov, lmi, design, results, errors)
globals().update({name: getattr(module, name) for module in _MODULES for name in module.__all__})
__all__ = [name for module in _MODULES for name in module.__all__] + ["scaling", "search", "validation"]
