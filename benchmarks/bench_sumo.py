"""Speed of one 300 s run of Sugiyama's 22-vehicle IDM ring: Eclipse SUMO (libsumo) against our kernel, in one process.

    python benchmarks/bench_sumo.py          # needs the sumo extra: pip install ".[sumo]"

Baseline: SUMO's run is the plain one here (its own simulator, step 0.1 s,
driven from Python step by step through libsumo: the guided vehicle's speed
set every step); ours is the compiled kernel at its default step 0.01 s.
Both without early stops, one trajectory, the same start. Last, SUMO against a
bare libsumo loop from the same start (only the steps and the guided
vehicle's speed set each step): what our plan, state reads and verdicts add.
"""

from __future__ import annotations

import numpy as np

from bench_core import timed
from traffic import simulate
from traffic.presets import preset
import traffic.sumo
from traffic.sumo import simulate_sumo


def _bare(ls, run, j, pos, vel, flags, final, window, x0, steps, speed_mode):
    """The loop of a bare libsumo script: step, and set the guided vehicle's speed each step."""
    ids = [f"v{i + 1}" for i in range(run.road.n)]
    ls.simulationStep()
    for _ in range(run.nsteps):
        ls.vehicle.setSpeed(ids[0], max(0.0, ls.vehicle.getSpeed(ids[0])))
        ls.simulationStep()
    steps[j] = run.nsteps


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
    loop, traffic.sumo._one = traffic.sumo._one, _bare
    try:
        _, bare_s = timed(lambda: simulate_sumo(ring, K, 1.0, **opts))
    finally:
        traffic.sumo._one = loop
    _, sumo_s = timed(lambda: simulate_sumo(ring, K, 1.0, **opts))
    print(f"300 s, guided, hold 1.0 s: simulate_sumo {sumo_s:5.2f} s, a bare libsumo loop {bare_s:5.2f} s -> "
          f"{sumo_s / bare_s:4.2f}x")


if __name__ == "__main__":
    main()
