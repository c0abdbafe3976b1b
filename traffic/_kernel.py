"""Compiled forward-Euler kernel of the nonlinear roads, ring and open, for every car-following model (numba)."""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np


class Settings(NamedTuple):
    """The scalars of one call of :func:`run_road` (numba takes a NamedTuple as one argument)."""

    length: float  # the ring's circumference; on the open road the head's position at time 0
    v_star: float
    mode: int  # 0 uncontrolled (the guided vehicles are OVM drivers), 1 acceleration, 2 velocity guidance
    hold_steps: int  # steps between the recorded samples of ||x|| (the hold, or the mean hold)
    nsteps: int
    dt: float
    a_min: float
    s_d: float  # the braking rule's spacing; -inf switches braking off
    d_nv: float
    d_v: float
    settle: float
    diverge: float
    stop_on_failure: bool
    rec_every: int
    window_start: int
    act_steps: int  # the drivers decide every act_steps steps (from step 0) and hold their acceleration between
    quantum: float  # instructions rounded to multiples of it (0: as computed)
    u_lo: float  # then saturated to [u_lo, u_hi] (-inf, inf: not)
    u_hi: float


@numba.njit(cache=True, inline="always")
def _V(s, s_st, s_go, v_max):
    if s <= s_st:
        return 0.0
    if s >= s_go:
        return v_max
    return v_max / 2 * (1 - math.cos(math.pi * (s - s_st) / (s_go - s_st)))


@numba.njit(cache=True, inline="always")
def _accel(kind, q, s, v, lead):
    """The driver's acceleration; `kind` and `q` as :meth:`CarFollowingModel.KERNEL` and ``kernel_parameters``."""
    if kind == 0:  # OVM: alpha, beta, s_st, s_go, v_max
        return q[0] * (_V(s, q[2], q[3], q[4]) - v) + q[1] * (lead - v)
    if kind == 1:  # IDM: v0, T, a, b, delta, s0, length
        gap = s - q[6]
        if gap <= 0.0:
            return -math.inf
        desired = q[5] + max(0.0, v * q[1] + v * (v - lead) / (2 * math.sqrt(q[2] * q[3])))
        return q[2] * (1 - (v / q[0]) ** q[4] - (desired / gap) ** 2)
    # FVDM: kappa, lam, V1, V2, C1, C2, length
    return q[0] * (q[2] + q[3] * math.tanh(q[4] * (s - q[6]) - q[5]) - v) + q[1] * (lead - v)


@numba.njit(cache=True, inline="always")
def _spacings(p, v, s, lead, ring, L, head_p, head_v, k):
    """Spacings and leaders' velocities: vehicle 1 follows vehicle n on the ring, the head on the open road."""
    n = p.size
    if ring:
        s[0] = p[n - 1] - p[0] + L
        lead[0] = v[n - 1]
    else:
        s[0] = head_p - p[0]
        lead[0] = head_v[min(k, head_v.size - 1)]
    for i in range(1, n):
        s[i] = p[i - 1] - p[i]
        lead[i] = v[i - 1]


@numba.njit(cache=True, parallel=True)
def run_road(p0, v0, head_v, kinds, params, lengths, s_star, K, guided, sigma, updates, acts, channels, cfg, out_p,
             out_v, sampled):
    """Integrate every trajectory; return per-trajectory flags and norms.

    Driver i follows the model ``kinds[i]`` with the parameters
    ``params[i]`` (:func:`_accel`; velocity guidance reads its relaxation and
    velocity-difference gain from ``params[i, 0:2]``), a spacing below
    ``lengths[i]`` is a collision, and `s_star` (n,) holds the equilibrium
    spacings; the guided vehicles' indices
    (0-based) are `guided` (m,), their instructions ``u = -K x`` (K of shape
    (m, 2n)). ``updates[j]`` are the steps at which trajectory j's
    instructions are computed (non-decreasing, from 0; padded past
    ``nsteps``), ``channels[j]`` which input each computes (-1: every input)
    and ``acts[j]`` the steps from which each acts: per input, the latest
    computed instruction whose step has come acts, none before the first (an
    overtaken one never does).

    `cfg` holds the scalars (:class:`Settings`). Ring (``head_v`` empty):
    vehicle 1 follows vehicle n, ``cfg.length`` is the circumference. Open
    road: vehicle 1 follows a head vehicle at position ``cfg.length`` at time
    0 with velocity ``head_v[k]`` in step ``k``. `sigma` (T, n) marks with its
    non-zero entries the vehicles whose acceleration errs (the paper's
    Bernoulli(0.5) draws); each of them gets ``d_nv + d_v ||x||`` added
    (non-vanishing and vanishing magnitude error). ``sampled[j, i]`` receives
    ``||x||`` at step ``i * hold_steps`` (the sampled state norm, whose growth
    rate decides a verdict).
    """
    L, v_star, mode = cfg.length, cfg.v_star, cfg.mode
    hold_steps, nsteps, dt = cfg.hold_steps, cfg.nsteps, cfg.dt
    a_min, s_d, d_nv, d_v, settle, diverge = cfg.a_min, cfg.s_d, cfg.d_nv, cfg.d_v, cfg.settle, cfg.diverge
    stop_on_failure, rec_every, window_start = cfg.stop_on_failure, cfg.rec_every, cfg.window_start
    act_steps, quantum, u_lo, u_hi = cfg.act_steps, cfg.quantum, cfg.u_lo, cfg.u_hi
    T, n = p0.shape
    collided = np.zeros(T, dtype=np.bool_)
    settled = np.zeros(T, dtype=np.bool_)
    diverged = np.zeros(T, dtype=np.bool_)
    final_norm = np.zeros(T)
    window_max = np.zeros(T)
    x0_norm = np.zeros(T)
    steps = np.zeros(T, dtype=np.int64)
    brakes = np.zeros(T, dtype=np.int64)
    clamps = np.zeros(T, dtype=np.int64)
    abort = np.zeros(1, dtype=np.int64)
    ring = head_v.size == 0
    m = guided.size
    for j in numba.prange(T):
        p = p0[j].copy()
        v = v0[j].copy()
        s = np.empty(n)
        a = np.empty(n)
        decided = np.zeros(n)
        lead = np.empty(n)
        u_hist = np.zeros((updates.shape[1], m))
        acting = np.full(m, -1)
        computed = 0
        head_p = L
        k = 0
        norm = 0.0
        while k < nsteps:
            if stop_on_failure and abort[0] != 0:
                break
            _spacings(p, v, s, lead, ring, L, head_p, head_v, k)
            sq = 0.0
            for i in range(n):
                sq += (s[i] - s_star[i]) ** 2 + (v[i] - v_star) ** 2
            norm = math.sqrt(sq)
            if k == 0:
                x0_norm[j] = norm
            if k % hold_steps == 0 and k // hold_steps < sampled.shape[1]:
                sampled[j, k // hold_steps] = norm
            if k >= window_start and norm > window_max[j]:
                window_max[j] = norm
            if rec_every > 0 and k % rec_every == 0:
                r = k // rec_every
                if r < out_p.shape[1]:
                    out_p[j, r, :] = p
                    out_v[j, r, :] = v
            if settle > 0 and norm <= settle * x0_norm[j]:
                settled[j] = True
                break
            if diverge > 0 and norm >= diverge * x0_norm[j]:
                diverged[j] = True
                if stop_on_failure:
                    abort[0] = 1
                break
            while computed < updates.shape[1] and k == updates[j, computed]:
                for c in range(m):
                    if channels[j, computed] < 0 or channels[j, computed] == c:
                        u = 0.0
                        for i in range(n):
                            u -= K[c, 2 * i] * (s[i] - s_star[i]) + K[c, 2 * i + 1] * (v[i] - v_star)
                        if quantum > 0.0:
                            u = quantum * math.floor(u / quantum + 0.5)
                        u = min(max(u, u_lo), u_hi)
                        u_hist[computed, c] = u
                computed += 1
            if k % act_steps == 0:
                for i in range(n):
                    decided[i] = _accel(kinds[i], params[i], s[i], v[i], lead[i])
            for i in range(n):
                a[i] = decided[i]
            if mode != 0:
                for c in range(m):
                    for e in range(computed - 1, acting[c], -1):
                        if acts[j, e] <= k and (channels[j, e] < 0 or channels[j, e] == c):
                            acting[c] = e
                            break
                    u = u_hist[acting[c], c] if acting[c] >= 0 else 0.0
                    g = guided[c]
                    if mode == 1:
                        a[g] = u
                    else:
                        a[g] = params[g, 0] * (v_star + u - v[g]) + params[g, 1] * (lead[g] - v[g])
            for i in range(n):
                if sigma[j, i] != 0.0:
                    a[i] += d_nv + d_v * norm
                # Emergency braking (Zheng et al. 2020), kept sensible at s <= s_d.
                if v[i] > lead[i] and (s[i] <= s_d
                                       or v[i] * v[i] - lead[i] * lead[i] >= 2 * abs(a_min) * (s[i] - s_d)):
                    a[i] = a_min
                    brakes[j] += 1
            hit = False
            if not ring:
                head_p += head_v[k] * dt
            for i in range(n):
                p[i] += v[i] * dt
                v[i] = v[i] + a[i] * dt
                if v[i] < 0.0:
                    v[i] = 0.0
                    clamps[j] += 1
            _spacings(p, v, s, lead, ring, L, head_p, head_v, k + 1)
            for i in range(n):
                if s[i] < lengths[i]:
                    hit = True
            k += 1
            if hit:
                collided[j] = True
                if stop_on_failure:
                    abort[0] = 1
                break
        if rec_every > 0 and k == nsteps and k % rec_every == 0 and k // rec_every < out_p.shape[1]:
            out_p[j, k // rec_every, :] = p
            out_v[j, k // rec_every, :] = v
        final_norm[j] = norm
        steps[j] = k
    return collided, settled, diverged, final_norm, window_max, x0_norm, steps, brakes, clamps
