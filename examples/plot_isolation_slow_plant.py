"""
Isolation on a slow process plant: structure, margins and a design for isolation
================================================================================

The three-tank benchmark (Amira DTS200, :mod:`sftc.plants.three_tank`) has time constants
of 25 to 600 s and four level sensors, two of them on tank 1, each with 1 mm of noise. Two
PI loops hold the levels of tanks 1 and 2 (sensor 0 and sensor 3). A small bias, 1.5 mm,
appears on sensor 0, the one the first loop feeds back.

Three questions, three answers:

1. *Can a bank of UIOs tell the sensors apart at all?* :func:`sftc.isolability` from the
   structure alone: yes.
2. *How large must a fault be?* The same function with the noise covariance, the pole
   region and the joint GLR's window and false-alarm rate gives the **margins**: at the
   usual region D(0.5, 0.45) a bias on sensor 0 must exceed about 2 mm.
3. *Which design does better?* ``design_uio_bank(..., objective="isolation")`` compares
   certified designs over pole regions and, within each, over the gain (the LMIs' and
   regional Riccati gains) by their worst pair's fault-to-noise gap, and picks a slow
   region matched to the plant with slow gains: the margin drops to about 0.2 mm, and the
   1.5 mm bias is isolated and compensated.

The comparison of the bank's tests (per-member chi2 and CUSUM, and the joint GLR of every
member's residual and fault estimate) runs in the closed loop; the loop compensates only a
hypothesis the test is confident of (:ref:`fdi-joint`).
"""

# %%
# Structure and margins at the usual region
# -----------------------------------------
import matplotlib.pyplot as plt
import numpy as np

import sftc
from sftc.plants.base import LinearPlant
from sftc.plants.three_tank import three_tank_model
from sftc.simulate import simulate_closed_loop

sys, op = three_tank_model()          # deviations from the operating levels, dt = 1 s
R = 1e-6                              # 1 mm of noise on every sensor
fast = sftc.design_uio_bank(sys, region=sftc.Disk(0.5, 0.45), noise_cov=R)
rep_fast = sftc.isolability(sys, noise_cov=R, bank=fast, window=50)
print(rep_fast)

# %%
# A design for isolation
# ----------------------
# The candidate regions, their worst-pair gap, and the one chosen.
slow = sftc.design_uio_bank(sys, objective="isolation", noise_cov=R)
print(slow.design_search)
rep_slow = sftc.isolability(sys, noise_cov=R, bank=slow, window=50)
print("smallest isolable fault per sensor (mm):",
      np.round(1e3 * rep_slow.min_isolable_fault, 2), "against",
      np.round(1e3 * rep_fast.min_isolable_fault, 2), "at D(0.5, 0.45)")

# %%
# The closed loop with a 1.5 mm bias on sensor 0
# ----------------------------------------------
PI = [dict(Kp=2e-3, Ki=2e-3 / 60.0, Kd=0.0), dict(Kp=2e-3, Ki=2e-3 / 60.0, Kd=0.0)]
T = 4000
t = np.arange(T) * 1.0
reference = np.vstack([0.05 * (t >= 100), 0.0 * t])   # tank 1 up by 5 cm, tank 2 held
fault = np.where(t >= 1500, 1.5e-3, 0.0)[None]
# the same noise in both runs: without and with the compensation
noise = np.repeat(1e-3 * np.random.default_rng(0).standard_normal((1, 4, T)), 2, axis=0)
rows = []
runs = {}
for design, bank in (("D(0.5, 0.45)", fast), ("isolation", slow)):
    for test in ("chi2", "cusum", "glr"):
        bank.configure(noise_cov=R, false_alarm=1e-3, test=test)
        sig = simulate_closed_loop(LinearPlant(sys), bank, PI, timepts=t,
                                   reference=reference, fault=fault, Fs=np.eye(4)[:, [0]],
                                   noise=noise, sftc=[False, True], threshold=0.0,
                                   feedback=[0, 3], control_inputs=[0, 1])
        nz = np.abs(sig.shat[1]) > 0
        isolated = np.where(nz.any(axis=0), np.argmax(nz, axis=0), -1)
        err = 1e3 * (sig.states[:, 0, -500:].mean(axis=1) - 0.05)
        rows.append((design, test, np.mean(isolated[1500:] == 0),
                     np.mean((isolated[1500:] >= 0) & (isolated[1500:] != 0)), err[0], err[1]))
        runs[design, test] = sig
print(f"{'design':14s} {'test':6s} {'isolated':>9s} {'wrong':>7s} "
      f"{'h1 error, no comp. (mm)':>24s} {'compensated (mm)':>17s}")
for design, test, share, wrong, e0, e1 in rows:
    print(f"{design:14s} {test:6s} {share:9.1%} {wrong:7.1%} {e0:24.2f} {e1:17.2f}")

# %%
# Tank 1's level, without and with the compensation of the joint GLR
fig, ax = plt.subplots(figsize=(7, 3.2))
for (design, test), style in ((("D(0.5, 0.45)", "glr"), "--"), (("isolation", "glr"), "-")):
    sig = runs[design, test]
    ax.plot(t, 1e3 * sig.states[1, 0], style, label=f"compensated, {design}")
ax.plot(t, 1e3 * runs["isolation", "glr"].states[0, 0], ":", color="gray",
        label="no compensation")
ax.axvline(1500, color="k", lw=0.5)
ax.set(xlabel="t (s)", ylabel="tank 1 level deviation (mm)", xlim=(1000, T),
       ylim=(45, 52))
ax.legend(loc="lower left", fontsize=8)
fig.tight_layout()
plt.show()
