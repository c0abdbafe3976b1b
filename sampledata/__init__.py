"""Zero-order-hold sampled-data systems: how long may a feedback be held?

* :mod:`~sampledata.loop`: :class:`HeldLoop`, what every held loop gives the analyses;
* :mod:`~sampledata.system`: :class:`SampledDataSystem` (``x' = A x + A1 x(t_k)``) and its lifted maps;
* :mod:`~sampledata.digital`: :class:`DigitalLoop`, a discrete (dynamic) controller held on a continuous plant;
* :mod:`~sampledata.exact`: exact periodic analysis (spectral radius, stability map, the limit, with reaction delay);
* :mod:`~sampledata.staggered`: :class:`StaggeredLoop`, groups of inputs refreshed one after another;
* :mod:`~sampledata.multirate`: :class:`MultirateLoop`, groups of inputs held on clocks of their own periods
  (drivers who decide every second beside a held instruction), and their exact limit;
* :mod:`~sampledata.specs`: timing as values (:class:`Holds`, :class:`Delay`, :class:`HoldFamily`,
  :class:`TimingModes`); :mod:`~sampledata.laws`: the laws behind them;
* :mod:`~sampledata.timing`: responses for any holds and delays; mean-square stability, the expected cost and
  almost-sure stability under random holds, as proved enclosures and certified bounds;
* :mod:`~sampledata.jitter`: the jitter margin (certified, Kao and Lincoln's test, and the exact bound);
* :mod:`~sampledata.lyapunov`: Props. 1, 3 and 5 of Li, Dong and Wu (Lyapunov bounds);
* :mod:`~sampledata.lmi`: verified certificates for every (aperiodic) hold up to a length: Prop. 2
  (Fridman's LK LMIs), its sound reaction-delay forms, Prop. 4 (H-infinity), the lifted maps (with
  jitter, staggered updates, and one certificate for a set of loops), and synthesis (H2, Cor. 1);
  :mod:`sampledata.lmi.solve` alone calls the solver;
* :mod:`~sampledata.cost`: the exact cost of a hold (Van Loan's discretised weights) and of a periodically
  held loop (``held_cost``), below the design, the expected cost and the syntheses;
* :mod:`~sampledata.design`: design for a hold: the sampled-data LQ regulator (``lqrd``), the cheapest gain
  certified for every hold up to a length; :mod:`~sampledata.random_design`: the gain of least expected cost
  under random holds;
* :mod:`~sampledata.safety`: safe and stable: level sets of a lifted certificate that held trajectories never
  leave, inside a polytope of safe states;
* :mod:`~sampledata.search`: the one grid search behind every certified hold limit;
* :mod:`~sampledata.options`: :class:`~sampledata.options.CertifyOptions`, how a certificate is searched and
  checked, with every default;
* :mod:`~sampledata.forms`: the table of certificate forms (:class:`Form`), one specification per form;
* :mod:`~sampledata.scaling`: the normalised loop that makes answers unit- and coordinate-free;
* :mod:`~sampledata.results`, :mod:`~sampledata.errors`, :mod:`~sampledata.validation`;
* :func:`one_blas_thread`: every computation above runs on one BLAS thread (its matrices are small).

The public names are the ``__all__`` of those modules, re-exported here by name.
"""

from . import (  # submodules, reached as sampledata.design etc.
    cost as cost,
    design as design,
    digital as digital,
    errors as errors,
    exact as exact,
    forms as forms,
    jitter as jitter,
    laws as laws,
    lmi as lmi,
    loop as loop,
    lyapunov as lyapunov,
    multirate as multirate,
    options as options,
    random_design as random_design,
    results as results,
    safety as safety,
    scaling as scaling,
    search as search,
    specs as specs,
    staggered as staggered,
    system as system,
    timing as timing,
    validation as validation,
)
from ._blas import one_blas_thread
from .cost import discretised_weights, held_cost
from .design import LQRD, HoldDesign, RandomHoldSynthesis, design_for_hold, lqrd, random_hold_state_feedback
from .digital import DigitalLoop, require_static
from .errors import (
    DimensionError,
    HoldLimitWarning,
    IllConditionedError,
    InvalidTypeError,
    InvalidValueError,
    MapOverflowError,
    MissingDataError,
    SampledDataError,
    TimeDomainError,
    UnknownFormError,
    UnstableLoopError,
)
from .exact import continuous_abscissa, periodic_hold_limit, spectral_radius, stability_map
from .jitter import JitterMargin, jitter_margin
from .lmi import (
    HinfCertificate,
    HinfHoldLimit,
    JitterCertificate,
    GuaranteedCost,
    LKSynthesis,
    LiftedSynthesis,
    delay_lmis,
    guaranteed_cost,
    fridman_lmis,
    h2_state_feedback,
    hinf_certificate,
    hinf_hold_limit,
    hinf_lmis,
    hinf_min_gamma,
    lifted_certificate,
    lifted_hold_limit,
    lifted_lmi,
    lifted_state_feedback,
    lk_certificate,
    lk_hold_limit,
    lk_state_feedback,
    LoopSet,
    multirate_certificate,
    multirate_hold_limit,
    multirate_safe_level,
    MultirateSafeSet,
    RobustCertificate,
    robust_certificate,
    robust_hold_limit,
    staggered_certificate,
    staggered_hold_limit,
    verify_certificate,
)
from .loop import HeldLoop
from .lyapunov import lyapunov_hold_bound, lyapunov_matrix, lyapunov_ultimate_bound
from .results import (
    AnswerKind,
    Certificate,
    CertifiedHoldLimit,
    Form,
    LimitReason,
    LyapunovBound,
    LyapunovForm,
    PeriodicHoldLimit,
    Probe,
    ProbeKind,
    SolverStats,
    Spent,
    StabilityMap,
    Status,
    Result,
    Summarised,
    UltimateBound,
    Verifiable,
    Verdict,
)
from .multirate import MultiratePeriodicLimit, MultirateLoop, multirate_periodic_limit
from .safety import SafeSet, fastest_decay, largest_safe_set, safe_level
from .staggered import StaggeredLoop
from .system import MAX_PENDING, SampledDataSystem
from .specs import Delay, HoldFamily, Holds, TimingModes
from .timing import (
    AlmostSureLimit,
    ExpectedCost,
    HoldPattern,
    LyapunovExponent,
    MeanSquareLimit,
    MeanSquareRadius,
    almost_sure_hold_limit,
    destabilising_pattern,
    expected_cost,
    hold_distribution,
    lyapunov_exponent,
    mean_square_hold_limit,
    mean_square_radius,
    held_response,
    HeldResponse,
)

__all__ = [
    "HeldLoop", "SampledDataSystem", "MAX_PENDING", "DigitalLoop", "require_static", "spectral_radius", "stability_map",
    "periodic_hold_limit", "continuous_abscissa", "StaggeredLoop", "MultirateLoop",
    "MultiratePeriodicLimit", "multirate_periodic_limit", "Holds", "Delay", "HoldFamily", "TimingModes",
    "held_response", "HeldResponse", "hold_distribution", "MeanSquareRadius", "ExpectedCost", "MeanSquareLimit",
    "mean_square_radius", "mean_square_hold_limit", "expected_cost", "HoldPattern", "destabilising_pattern",
    "LyapunovExponent", "AlmostSureLimit", "lyapunov_exponent", "almost_sure_hold_limit", "JitterMargin",
    "jitter_margin", "lyapunov_hold_bound", "lyapunov_matrix", "lyapunov_ultimate_bound", "lk_certificate",
    "fridman_lmis", "lk_hold_limit", "delay_lmis", "lifted_certificate", "lifted_hold_limit", "lifted_lmi",
    "HinfCertificate", "HinfHoldLimit", "hinf_certificate", "hinf_min_gamma", "hinf_hold_limit", "hinf_lmis",
    "JitterCertificate", "LoopSet", "RobustCertificate", "robust_certificate", "robust_hold_limit",
    "staggered_certificate", "staggered_hold_limit", "multirate_certificate", "multirate_hold_limit",
    "multirate_safe_level", "MultirateSafeSet", "h2_state_feedback", "lk_state_feedback", "LKSynthesis",
    "GuaranteedCost", "guaranteed_cost", "LiftedSynthesis", "lifted_state_feedback", "verify_certificate",
    "discretised_weights", "held_cost", "LQRD", "HoldDesign", "lqrd", "design_for_hold", "RandomHoldSynthesis",
    "random_hold_state_feedback", "SafeSet", "safe_level", "largest_safe_set", "fastest_decay", "Summarised", "Result",
    "Verifiable", "AnswerKind", "Verdict", "Status", "Form", "LyapunovForm", "LimitReason", "Spent", "ProbeKind",
    "SolverStats", "Certificate", "Probe", "CertifiedHoldLimit", "LyapunovBound", "StabilityMap", "PeriodicHoldLimit",
    "UltimateBound", "SampledDataError", "DimensionError", "InvalidValueError", "InvalidTypeError", "MapOverflowError",
    "TimeDomainError", "UnstableLoopError", "MissingDataError", "IllConditionedError", "UnknownFormError",
    "HoldLimitWarning", "one_blas_thread", "scaling", "search", "validation", "specs", "laws",
]


def __getattr__(name: str):
    # sampledata.simulate (0.2) is held_response: traffic.simulate is the traffic simulator
    if name == "simulate":
        import warnings

        warnings.warn("sampledata.simulate is deprecated: it is sampledata.held_response (traffic.simulate is the "
                      "nonlinear traffic simulator)", DeprecationWarning, stacklevel=2)
        return held_response
    raise AttributeError(f"module 'sampledata' has no attribute {name!r}")
