"""LMI certificates; :mod:`sampledata.lmi.solve` alone talks to the solver.

The public names are each module's ``__all__``, re-exported here by name and
by :mod:`sampledata`.
"""

from . import (  # submodules, reached as sampledata.design etc.
    delay as delay,
    guaranteed as guaranteed,
    hinf as hinf,
    jitter as jitter,
    krasovskii as krasovskii,
    lifted as lifted,
    lifted_synthesis as lifted_synthesis,
    limit as limit,
    multirate as multirate,
    recheck as recheck,
    robust as robust,
    staggered as staggered,
    synthesis as synthesis,
)
from .delay import delay_lmis
from .guaranteed import GuaranteedCost, guaranteed_cost
from .hinf import HinfCertificate, HinfHoldLimit, hinf_certificate, hinf_hold_limit, hinf_lmis, hinf_min_gamma
from .jitter import JitterCertificate
from .krasovskii import fridman_lmis, lk_certificate
from .lifted import lifted_certificate, lifted_hold_limit, lifted_lmi
from .lifted_synthesis import LiftedSynthesis, lifted_state_feedback
from .limit import lk_hold_limit
from .recheck import verify_certificate
from .robust import LoopSet, RobustCertificate, robust_certificate, robust_hold_limit
from .staggered import staggered_certificate, staggered_hold_limit
from .multirate import MultirateSafeSet, multirate_certificate, multirate_hold_limit, multirate_safe_level
from .synthesis import LKSynthesis, h2_state_feedback, lk_state_feedback

__all__ = [
    "lk_certificate", "fridman_lmis", "lk_hold_limit", "delay_lmis", "lifted_certificate", "lifted_hold_limit",
    "lifted_lmi", "HinfCertificate", "HinfHoldLimit", "hinf_certificate", "hinf_min_gamma", "hinf_hold_limit",
    "hinf_lmis", "JitterCertificate", "LoopSet",
    "RobustCertificate", "robust_certificate", "robust_hold_limit", "staggered_certificate",
    "staggered_hold_limit", "multirate_certificate", "multirate_hold_limit",
    "multirate_safe_level", "MultirateSafeSet",
    "h2_state_feedback", "lk_state_feedback", "LKSynthesis", "GuaranteedCost", "guaranteed_cost",
    "LiftedSynthesis", "lifted_state_feedback",
    "verify_certificate",
]
