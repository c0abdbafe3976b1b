"""The drawing of :meth:`sampledata.SafeSet.plot`: a slice of the set and of its polytope (matplotlib on call)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .errors import InvalidValueError

if TYPE_CHECKING:
    from .safety import SafeSet

__all__ = ["draw_slice"]


def draw_slice(safe: SafeSet, ax, states: tuple[int, int]):
    """The set ``x'Px <= level`` and the rows ``H x = b`` on the plane of `states`, the other states 0.

    Parameters
    ----------
    safe : SafeSet
    ax : matplotlib Axes or None
    states : (int, int)

    Returns
    -------
    matplotlib Axes
    """
    import matplotlib.pyplot as plt

    n = safe.H.shape[1]
    i, j = (int(k) for k in states)
    if not (0 <= i < n and 0 <= j < n and i != j):
        raise InvalidValueError(f"states must be two different states in [0, {n}); got {states!r}")
    if ax is None:
        _, ax = plt.subplots(figsize=(5, 4), constrained_layout=True)
    reach = []
    if safe.certified and safe.P is not None:
        Pij = safe.P[np.ix_([i, j], [i, j])]
        w, V = np.linalg.eigh(Pij)
        angle = np.linspace(0.0, 2 * np.pi, 200)
        ring = V @ (np.sqrt(safe.level / w)[:, None] * np.vstack([np.cos(angle), np.sin(angle)]))
        ax.plot(ring[0], ring[1], color="#3d8b3d", lw=1.5, label=f"x'Px <= {safe.level:.3g} (certified)")
        reach = [float(np.abs(ring).max())]
    rows = [(h, b) for h, b in zip(safe.H[:, [i, j]], safe.b) if np.any(h != 0)]
    reach += [float(b / np.abs(h).max()) for h, b in rows]
    span = 1.3 * max(reach) if reach else 1.0
    t = np.linspace(-span, span, 2)
    for k, (h, b) in enumerate(rows):
        label = "H x = b (a row)" if k == 0 else None
        if abs(h[1]) >= abs(h[0]):
            ax.plot(t, (b - h[0] * t) / h[1], color="#c0392b", lw=0.8, label=label)
        else:
            ax.plot((b - h[1] * t) / h[0], t, color="#c0392b", lw=0.8, label=label)
    ax.set(xlim=(-span, span), ylim=(-span, span), xlabel=f"state {i}", ylabel=f"state {j}",
           title=f"safe set, every hold pattern up to {safe.delta:g} (other states 0)")
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.18), ncol=2, frameon=False)
    return ax
