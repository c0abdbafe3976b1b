"""LMI certificates; :mod:`sampledata.lmi.solve` alone talks to the solver."""

from .krasovskii import fridman_lmis, lk_certificate, lk_hold_limit
from .synthesis import h2_state_feedback

__all__ = ["fridman_lmis", "lk_certificate", "lk_hold_limit", "h2_state_feedback"]
