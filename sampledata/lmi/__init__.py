"""LMI certificates; :mod:`sampledata.lmi.solve` alone talks to the solver."""

from .delay import delay_lmis
from .krasovskii import fridman_lmis, lk_certificate
from .limit import lk_hold_limit
from .lifted import lifted_certificate, lifted_hold_limit, lifted_lmi
from .hinf import HinfCertificate, HinfHoldLimit, hinf_certificate, hinf_hold_limit, hinf_lmis, hinf_min_gamma
from .synthesis import LKSynthesis, h2_state_feedback, lk_state_feedback

__all__ = [
    "fridman_lmis", "delay_lmis", "lk_certificate", "lk_hold_limit", "h2_state_feedback",
    "hinf_lmis", "hinf_certificate", "hinf_min_gamma", "hinf_hold_limit", "HinfCertificate", "HinfHoldLimit",
    "lk_state_feedback", "LKSynthesis", "lifted_certificate", "lifted_hold_limit", "lifted_lmi",
]
