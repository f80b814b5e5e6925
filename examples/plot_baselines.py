"""
UIO vs EKF/UKF on the fault library
===================================

The certified unknown input observer against the two Kalman-filter baselines of
:mod:`sftc.baselines`, :class:`~sftc.baselines.FaultEKF` and
:class:`~sftc.baselines.FaultUKF` (filterpy, with the sensor fault in the state as a
random walk, tuned by the single rule of :func:`~sftc.baselines.kalman_tuning`), on every
fault of :mod:`sftc.faults`. All three run in the same closed loop
(:func:`sftc.simulate.simulate_closed_loop`: PID of the paper, residual :math:`y - C\\hat x`,
threshold and compensation (56)) on the two-sensor paper plant, with the paper's
disturbance and a little measurement noise. The full comparison over many seeds and on
the physical actuator is the campaign of :doc:`/benchmarks`.
"""

# %%
# Plant, estimators, scenario
# ---------------------------
import control as ct
import matplotlib.pyplot as plt
import numpy as np

import sftc
from sftc.baselines import FaultEKF, FaultUKF
from sftc.campaign import SensorFaultInjector, run_metrics
from sftc.casestudy import THRESHOLD
from sftc.faults import FAULTS, make_fault
from sftc.pid import PAPER_GAINS
from sftc.simulate import LinearPlant, simulate_closed_loop

A = [[1, 0.001, 0], [0, 0.9998, 0.0005], [0, -0.2911, 0.2311]]  # the paper's A_k
B = [[0.02], [0], [0]]
C2 = [[1, 0, 0], [1, 0, 0]]
Fs, Dd = [[1.0], [0.0]], [[0.0], [0.0], [1.0]]
sys2 = ct.ss(A, B, C2, 0, dt=1e-3)

noise_std = 0.002                                  # mm, on both sensors
scenario = sftc.Scenario(t_final=3.0, disturbance=True, measurement_noise=noise_std, seed=0)
t = scenario.timepts
d = scenario.disturbance_signal()
noise = scenario.noise(n_runs=2)                   # row i: sensor i

uio = sftc.design_uio(sys2, Fs=Fs, Dd=Dd, region=sftc.Disk(0.5, 0.45))
# the tuning rule's inputs, in this plant's units (mm): noise, disturbance RMS, the fault's
# expected rate of change (0.75 mm in 0.1 s) and the sensors' resolution (1 um)
tuning = dict(noise_std=noise_std, disturbance_rms=scenario.disturbance_amplitude / np.sqrt(3),
              fault_rate=7.5, resolution=1e-3)
estimators = {"uio": uio,
              "ekf": FaultEKF.from_observer(uio, **tuning),
              "ukf": FaultUKF.from_observer(uio, **tuning)}
for name, est in estimators.items():
    print(f"{name}: {est!r}")

# %%
# The fault library
# -----------------
# Every kind with its default parameters (active on [0.6, 2) s of this 3-s record, sizes
# comparable to the paper's fault), as seen on a constant measurement of 1.5 mm:
faults = {kind: make_fault(kind, t, seed=1) for kind in FAULTS}
fig, axes = plt.subplots(len(faults), 1, sharex=True, figsize=(7, 8))
for ax, (kind, f) in zip(axes, faults.items()):
    ax.plot(t, f.apply(np.full(t.size, 1.5), t), "C0", lw=0.8)
    ax.set_ylabel(kind, rotation=0, ha="right", fontsize=8)
axes[-1].set_xlabel("time (s)")
fig.suptitle("faulty measurement of a constant 1.5 mm, per fault kind")
fig.tight_layout()

# %%
# Closed-loop runs
# ----------------
# Gain and stuck-at faults act on the *true* measurement, which exists only inside the
# loop; the ``sensor_fault`` hook of :func:`~sftc.simulate.simulate_closed_loop` applies
# any fault exactly, step by step (here through :class:`~sftc.campaign.SensorFaultInjector`),
# and records the equivalent additive fault for the ground truth in ``sig.fault``.
rows, shat = [], {}
for kind, f in faults.items():
    for name, est in estimators.items():
        sig = simulate_closed_loop(LinearPlant(sys2, Dd=Dd), est, PAPER_GAINS, timepts=t,
                                   reference=scenario.reference(), noise=noise[None],
                                   sensor_fault=SensorFaultInjector([f], Fs), Fs=Fs,
                                   disturbance=d[None], initial_state=[1.5, 0, 0],
                                   threshold=THRESHOLD)
        m = run_metrics(t, sig, 0, f, sig.fault[0], grace=0.1)
        rows.append({"config": "two sensors", "estimator": name, "fault": kind,
                     "status": "ok", **m})
        shat[kind, name] = sig.shat[0, 0]
    shat[kind, "true"] = sig.fault[0, 0]

# %%
# Fault estimates
# ---------------
fig, axes = plt.subplots(4, 2, figsize=(9, 8))  # the last panel is a bar chart
for ax, kind in zip(axes.ravel(), faults):
    ax.plot(t, shat[kind, "true"], "k", lw=1.2, label="fault")
    for name, style in (("uio", "C0-"), ("ekf", "C1--"), ("ukf", "C2:")):
        ax.plot(t, shat[kind, name], style, lw=1, label=name)
    ax.set_title(kind, fontsize=9)
    ax.tick_params(labelsize=7)
axes[3, 0].set_xlabel("time (s)")
axes[0, 0].legend(fontsize=7, ncol=2)
ax = axes.ravel()[-1]
rmse = {(r["fault"], r["estimator"]): r["fault_rmse"] for r in rows}
x = np.arange(len(faults))
for j, (name, color) in enumerate((("uio", "C0"), ("ekf", "C1"), ("ukf", "C2"))):
    ax.bar(x + (j - 1) * 0.27, [rmse[k, name] for k in faults], 0.27, color=color, label=name)
ax.set_yscale("log")
ax.set_xticks(x, list(faults), rotation=45, fontsize=7)
ax.set_title("fault-estimate RMS error (mm)", fontsize=9)
fig.tight_layout()

# %%
# Scores
# ------
# One run per cell (the campaign repeats this over seeds and randomised faults): the
# fault-estimate errors (mm), the detection delay of the alarm of (56) and the
# true tracking error (mm).
print(f"{'fault':13s} {'estimator':9s} {'RMSE':>8s} {'max err':>8s} {'delay ms':>9s} "
      f"{'track RMS':>10s}")
for r in rows:
    print(f"{r['fault']:13s} {r['estimator']:9s} {r['fault_rmse']:8.4f} "
          f"{r['fault_max_error']:8.4f} {1e3 * r['detection_delay']:9.1f} "
          f"{r['tracking_rmse']:10.4f}")

plt.show()  # run as a script: show the figures (the gallery collects them)
