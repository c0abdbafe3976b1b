"""Certificates of the classic sampled-data benchmark.

x' = [[0, 1], [0, -0.1]] x + [[0], [0.1]] u,  u = -[3.75, 11.5] x(t_k)
"""

import control
import numpy as np

import sampledata as sd

plant = control.ss([[0, 1], [0, -0.1]], [[0], [0.1]], np.eye(2), 0)
sys = sd.SampledDataSystem(plant, [[3.75, 11.5]])

exact = sd.periodic_hold_limit(sys)
lk = sd.lk_hold_limit(sys)
lyap = sd.lyapunov_hold_bound(sys)

print(f"exact periodic hold limit    {exact:.6f} s   (spectral radius of the lifted map reaches 1)")
print(f"Prop. 2 (Fridman LK) limit   {lk.delta:.2f} s       certified for every hold <= it, "
      f"verified margin {lk.certificate.margin:.2e}, solver supremum {lk.supremum:.4f} s")
print(f"Prop. 1 (Lyapunov) bound     {lyap.delta:.4f} s     (c' = 1; sigma_max(P) = {lyap.sigma_max_P:.3f})")
print(f"probes: {len(lk.probes)}, wall time {lk.wall_time:.2f} s")
for name, mat in lk.certificate.matrices.items():
    print(f"{name} =\n{np.array2string(mat, precision=5)}")
