"""Zero-order-hold sampled-data systems: how long may a feedback be held?

Exact limits for periodic holds (the lifted map), the Lyapunov bound of
Li, Dong and Wu's Prop. 1, and verified Lyapunov-Krasovskii certificates
(Prop. 2, after Fridman) for every hold up to a given length.
"""

from .errors import (
    DimensionError,
    HoldLimitWarning,
    InvalidValueError,
    MissingDataError,
    SampledDataError,
    TimeDomainError,
    UnstableLoopError,
)
from .exact import continuous_abscissa, periodic_hold_limit, spectral_radius, stability_map
from .lmi import (
    HinfCertificate,
    HinfHoldLimit,
    delay_lmis,
    fridman_lmis,
    lifted_certificate,
    lifted_hold_limit,
    lifted_lmi,
    h2_state_feedback,
    hinf_certificate,
    hinf_hold_limit,
    hinf_lmis,
    hinf_min_gamma,
    lk_certificate,
    lk_hold_limit,
    lk_state_feedback,
    LKSynthesis,
)
from .lyapunov import lyapunov_hold_bound, lyapunov_matrix, lyapunov_ultimate_bound
from .results import (
    Certificate,
    CertifiedHoldLimit,
    Form,
    LimitReason,
    LyapunovBound,
    PeriodicHoldLimit,
    Probe,
    SolverStats,
    StabilityMap,
    Status,
    UltimateBound,
)
from .system import SampledDataSystem
from . import scaling, validation

__all__ = [
    "SampledDataSystem",
    "scaling",
    "validation",
    "spectral_radius",
    "stability_map",
    "periodic_hold_limit",
    "continuous_abscissa",
    "lyapunov_hold_bound",
    "lyapunov_matrix",
    "lyapunov_ultimate_bound",
    "UltimateBound",
    "lk_certificate",
    "lk_hold_limit",
    "fridman_lmis",
    "lifted_certificate",
    "lifted_hold_limit",
    "lifted_lmi",
    "delay_lmis",
    "h2_state_feedback",
    "lk_state_feedback",
    "LKSynthesis",
    "hinf_lmis",
    "hinf_certificate",
    "hinf_min_gamma",
    "hinf_hold_limit",
    "HinfCertificate",
    "HinfHoldLimit",
    "Status",
    "SolverStats",
    "Certificate",
    "Form",
    "LimitReason",
    "Probe",
    "CertifiedHoldLimit",
    "LyapunovBound",
    "StabilityMap",
    "PeriodicHoldLimit",
    "SampledDataError",
    "DimensionError",
    "InvalidValueError",
    "TimeDomainError",
    "UnstableLoopError",
    "MissingDataError",
    "HoldLimitWarning",
]
