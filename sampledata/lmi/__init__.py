"""LMI certificates; :mod:`sampledata.lmi.solve` alone talks to the solver."""

from .krasovskii import fridman_lmis, lk_certificate, lk_hold_limit

__all__ = ["fridman_lmis", "lk_certificate", "lk_hold_limit"]
