"""2 x 2 blocks of the linearised car-following error dynamics (paper Eq. 9-10)."""

from __future__ import annotations

import numpy as np

GUIDANCE = ("acceleration", "velocity")


def blocks(a1: float, a2: float, a3: float, alpha: float, guidance: str):
    """``D1, D2`` (unguided) and ``C1, C2, B1`` (guided) for the state (s~, v~)."""
    D1 = np.array([[0.0, -1.0], [a1, -a2]])
    D2 = np.array([[0.0, 1.0], [0.0, a3]])
    if guidance == "acceleration":
        C1 = np.array([[0.0, -1.0], [0.0, 0.0]])
        C2 = np.array([[0.0, 1.0], [0.0, 0.0]])
        B1 = np.array([[0.0], [1.0]])
    else:
        C1 = np.array([[0.0, -1.0], [0.0, -a2]])
        C2 = np.array([[0.0, 1.0], [0.0, a3]])
        B1 = np.array([[0.0], [alpha]])
    return D1, D2, C1, C2, B1


def labels(n: int) -> list[str]:
    return [f"{q}~{i}" for i in range(1, n + 1) for q in ("s", "v")]
