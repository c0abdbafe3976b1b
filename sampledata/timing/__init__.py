"""Timing as it is: responses for any holds, and holds and delays drawn at random.

* :mod:`~sampledata.timing.response`: :func:`held_response`, the exact response to
  any sequence of holds and reaction delays;
* :mod:`~sampledata.timing.moments`: mean-square stability and the expected
  cost under random holds (and delays, and Markov timing modes), as proved
  enclosures: :func:`mean_square_radius`, :func:`expected_cost`;
  :mod:`~sampledata.timing.limits`: :func:`mean_square_hold_limit`;
* :mod:`~sampledata.timing.almost_sure`: almost-sure stability, the top
  Lyapunov exponent: :func:`lyapunov_exponent` (a Monte Carlo estimate and a
  certified upper bound), :func:`almost_sure_hold_limit`;
* :mod:`~sampledata.timing.patterns`: :func:`destabilising_pattern`, the
  worst repeated pattern of holds in a box;
* :mod:`~sampledata.timing.enclose`, :mod:`~sampledata.timing.growth`,
  :mod:`~sampledata.timing.model` and :mod:`~sampledata.timing.flows`: the
  proved enclosures of expectations over a law, the bounds of a flow's growth
  behind their tails, the model a loop and its timing make (point map,
  witnesses, sandwiches), and a loop's lifted map as one matrix exponential.

The timing itself is given as values (:mod:`sampledata.specs`: ``Holds``,
``Delay``, ``HoldFamily``, ``TimingModes``); the laws behind them are
:mod:`sampledata.laws`.

Mean-square stability is not the worst-case claim of the certificates: a loop
can be mean-square stable with holds that are unstable when repeated, and it
promises that ``E |z_k|^2 -> 0`` for independent holds of that law, nothing
about one unlucky sequence. Almost-sure stability is weaker still and is what
one trajectory sees: the second moment can be carried by rare long holds.
"""

from .almost_sure import AlmostSureLimit, LyapunovExponent, almost_sure_hold_limit, lyapunov_exponent
from .limits import MeanSquareLimit, mean_square_hold_limit
from .moments import ExpectedCost, MeanSquareRadius, expected_cost, hold_distribution, mean_square_radius
from .patterns import HoldPattern, destabilising_pattern
from .response import HeldResponse, held_response

__all__ = ["held_response", "HeldResponse", "hold_distribution", "MeanSquareRadius", "ExpectedCost", "MeanSquareLimit",
           "mean_square_radius", "mean_square_hold_limit", "expected_cost", "HoldPattern", "destabilising_pattern",
           "LyapunovExponent", "AlmostSureLimit", "lyapunov_exponent", "almost_sure_hold_limit"]
