"""A digital PI speed controller of a DC motor: how far may its period be stretched?

Plant: the DC motor of the Control Tutorials for MATLAB and Simulink (CTMS,
"DC Motor Speed: System Modeling"): J = 0.01 kg m^2, b = 0.1 N m s, K = 0.01
N m/A, R = 1 ohm, L = 0.5 H, speed from voltage P(s) = K / ((J s + b)(L s + R) + K^2).
Controller: CTMS's PI gains Kp = 100, Ki = 200, discretised by Tustin at 0.05 s.

    python examples/digital_servo.py
"""

import control
import numpy as np
import scipy.linalg

import sampledata as sd

J, b, K, R, L = 0.01, 0.1, 0.01, 1.0, 0.5
PLANT = control.tf([K], [J * L, J * R + b * L, b * R + K**2])
PERIOD = 0.05
CONTROLLER = control.sample_system(control.tf([100.0, 200.0], [1.0, 0.0]), PERIOD, method="tustin")


def hybrid_peak(loop: sd.DigitalLoop, hold: float, holds: int = 200, substeps: int = 20) -> float:
    """Largest |state| over the last tenth of a simulated run of the hybrid loop (plant stepped
    exactly between samples, controller at the samples), from a unit initial speed error."""
    P, C = control.ss(PLANT), control.ss(CONTROLLER)
    n = P.nstates
    step = scipy.linalg.expm(np.block([[P.A, P.B], [np.zeros((1, n + 1))]]) * (hold / substeps))
    x, xc = np.linalg.pinv(P.C) @ np.ones(1), np.zeros(C.nstates)
    peaks = []
    for _ in range(holds):
        e = -(P.C @ x)
        u = C.C @ xc + C.D @ e
        xc = C.A @ xc + C.B @ e
        for _ in range(substeps):
            x = step[:n, :n] @ x + step[:n, n:] @ u
        peaks.append(np.linalg.norm(np.concatenate([x, xc])))
    return max(peaks[-holds // 10:])


def main() -> dict:
    loop = sd.DigitalLoop(PLANT, CONTROLLER)
    limit = sd.periodic_hold_limit(loop)
    smap = sd.stability_map(loop, np.arange(0.005, 3 * float(limit), 0.005))
    below, above = 0.9 * float(limit), 1.1 * float(limit)
    out = {"nominal period": PERIOD, "radius at the nominal period": sd.spectral_radius(loop, PERIOD),
           "exact periodic limit": float(limit), "stable intervals": smap.intervals,
           f"simulated peak at {below:.3f} s": hybrid_peak(loop, below),
           f"simulated peak at {above:.3f} s": hybrid_peak(loop, above)}
    out["exact limit, outputs 0.01 s late"] = float(sd.periodic_hold_limit(loop, reaction_delay=0.01))
    lifted = sd.lifted_hold_limit(loop, 0.001)
    out["lifted certificate"] = lifted.certificate.claim if lifted.certified else lifted.certificate.message
    try:
        sd.lk_hold_limit(loop)
    except ValueError as exc:
        out["Prop. 2 (LK)"] = f"not applicable: {str(exc).split(':')[0]}"
    return out


if __name__ == "__main__":
    for key, value in main().items():
        print(f"{key:32s} {value}")
