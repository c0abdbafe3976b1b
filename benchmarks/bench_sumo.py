"""Speed of one 300 s run of Sugiyama's 22-vehicle IDM ring: Eclipse SUMO (libsumo) against our kernel, in one process.

    python benchmarks/bench_sumo.py          # needs the sumo extra: pip install ".[sumo]"

Baseline: SUMO's run is the plain one here (its own simulator, step 0.1 s,
driven from Python step by step through libsumo: the guided vehicle's speed
set every step); ours is the compiled kernel at its default step 0.01 s.
Both without early stops, one trajectory, the same start.
"""

from __future__ import annotations

import numpy as np

from bench_core import timed
from traffic import simulate
from traffic.presets import preset
from traffic.sumo import simulate_sumo


def main() -> None:
    ring = preset("sugiyama").road()
    K = ring.h2_controller()
    opts = dict(trajectories=1, horizon=300.0, settle=0.0, diverge=0.0, record_every=1.0)
    simulate(ring, K, 1.0, **opts)  # compile the kernel first
    for label, gain in (("no guidance", None), ("guided, hold 1.0 s", K)):
        theirs, sumo_s = timed(lambda: simulate_sumo(ring, gain, 1.0, **opts))
        ours, ours_s = timed(lambda: simulate(ring, gain, 1.0, **opts))
        print(f"300 s, 22 IDM vehicles, {label}: SUMO {sumo_s:5.2f} s ({theirs.verdict.label}, spread "
              f"{np.nanmax(theirs.speed_spread):.2f} m/s), ours {ours_s:5.2f} s ({ours.verdict.label}, spread "
              f"{np.nanmax(ours.speed_spread):.2f} m/s) -> ours {sumo_s / ours_s:5.1f}x faster")


if __name__ == "__main__":
    main()
