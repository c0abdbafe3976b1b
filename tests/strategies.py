"""Hypothesis strategies shared by the property tests."""

import control
import numpy as np
from hypothesis import strategies as st

import sampledata as sd


@st.composite
def stabilised_plants(draw):
    n = draw(st.integers(2, 3))
    entries = st.floats(-2, 2, allow_nan=False, width=32)
    A = np.array(draw(st.lists(entries, min_size=n * n, max_size=n * n))).reshape(n, n)
    B = np.array(draw(st.lists(entries, min_size=n, max_size=n))).reshape(n, 1)
    ctrb = np.hstack([np.linalg.matrix_power(A, k) @ B for k in range(n)])
    if np.linalg.svd(ctrb, compute_uv=False).min() < 1e-2:
        return None
    K, _, _ = control.lqr(A, B, np.eye(n), 1.0)
    return sd.SampledDataSystem(control.ss(A, B, np.eye(n), 0), K)
