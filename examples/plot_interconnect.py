"""
Using the observer inside ``ct.interconnect``
=============================================

:meth:`~sftc.UnknownInputObserver.to_iosystem` turns a designed observer into a
:class:`control.StateSpace` whose inputs are the measurements followed by the known
controls (``y[k]``, ``u[j]``, as :func:`control.create_estimator_iosystem` orders them) and
whose outputs are ``xhat[i]``, ``shat[j]``, ``yhat[k]`` and the residual ``r[k]``. With it,
the whole sensor-fault-tolerant loop of the paper's Figure 2 (plant, faulty sensor, UIO,
compensation (56), PID) is an ordinary python-control interconnection.
"""

# %%
# The blocks
# ----------
import control as ct
import matplotlib.pyplot as plt
import numpy as np

import sftc
from sftc.casestudy import THRESHOLD
from sftc.detection import SensorFaultCompensator
from sftc.pid import PAPER_GAINS
from sftc.casestudy.scenario import paper_fault, reference

Ts = 1e-3
A = [[1, 0.001, 0], [0, 0.9998, 0.0005], [0, -0.2911, 0.2311]]  # the paper's A_k
B = [[0.02], [0], [0]]
C2 = [[1, 0, 0], [1, 0, 0]]                                      # two position sensors
plant = ct.ss(A, B, C2, 0, dt=Ts, states=["x_p", "v_p", "a_p"])
obs = sftc.design_uio(plant, Fs=[[1], [0]], Dd=[[0], [0], [1]], region=sftc.Disk(0.5, 0.45))
uio = obs.to_iosystem(name="uio")
print("inputs: ", uio.input_labels)
print("outputs:", uio.output_labels)
print("states: ", uio.state_labels)

# %%
# The fault enters sensor 0: :func:`sftc.with_sensor_faults` adds the fault input
# ``s[0]`` to the plant (outputs ``y[k]`` measured, ``ytrue[k]`` fault-free). The switch of
# (56), :meth:`sftc.detection.SensorFaultCompensator.to_iosystem`, takes the
# measurements and the estimates and returns the compensated measurement
# :math:`y_c = y - F_s\hat s` while the residual :math:`|y - C\hat x|` exceeds the
# threshold (0.05 mm), and :math:`y` otherwise. The PID of the paper is
# :meth:`sftc.PID.to_iosystem` (backward-Euler integral, backward-difference derivative),
# reading the reference ``y_r`` and ``yc[0]`` and driving ``u[0]``. Every block uses the
# names of :mod:`sftc.interconnect`, so ``ct.interconnect`` connects them by name.
sensors = sftc.with_sensor_faults(plant, Fs=[[1], [0]], name="plant")
switch = SensorFaultCompensator(Fs=[[1], [0]], C=obs.plant_C,
                                threshold=THRESHOLD).to_iosystem("switch", dt=Ts)
print("switch:", switch.input_labels, "->", switch.output_labels)
pid = sftc.PID(**PAPER_GAINS, dt=Ts).to_iosystem("pid")
print("pid:", pid.input_labels, "->", pid.output_labels)

loop = ct.interconnect(
    [sensors, uio, switch, pid],
    inputs=["y_r", "s[0]"], outputs=["ytrue[0]", "y[0]", "yc[0]", "shat[0]", "alarm"],
    check_unused=False,  # yhat, r of the UIO and yc[1] are not used in this loop
    name="sftc_loop")
print(type(loop).__name__, "with", loop.nstates, "states:", loop.state_labels)

# %%
# Simulation of the paper's scenario
# ----------------------------------
# Reference (57) and fault (58) on sensor 0 for 15 s, no disturbance. The plant starts at
# rest on the reference (1.5 mm) and the observer at the true state with zero fault
# estimate; the observer's own state is :math:`z_0 = \hat{\bar x}_0 - H y_0`.
t = np.arange(15001) * Ts
r = reference(t)
s = paper_fault(t)
x0 = {"x_p": 1.5}
xbar0 = np.array([1.5, 0.0, 0.0, 0.0])
z0 = xbar0 - obs.H @ np.array([1.5, 1.5])
X0 = np.zeros(loop.nstates)
for i, label in enumerate(loop.state_labels):
    if label.startswith("plant_"):
        X0[i] = x0.get(label.removeprefix("plant_"), 0.0)
    elif label.startswith("uio_z["):
        X0[i] = z0[int(label[len("uio_z["):-1])]
resp = ct.input_output_response(loop, t, np.vstack([r, s]), X0=X0)
ytrue, y0, yc, shat, alarm = resp.outputs

fig, axes = plt.subplots(3, 1, sharex=True, figsize=(7, 7))
axes[0].plot(t, r, "k:", label="reference (57)")
axes[0].plot(t, y0, "C7", lw=0.8, label="faulty sensor y[0]")
axes[0].plot(t, ytrue, "C0", label="position")
axes[0].set_ylabel("mm")
axes[0].legend(fontsize=8)
axes[1].plot(t, s, "k", label="fault (58)")
axes[1].plot(t, shat, "C3--", label="shat[0]")
axes[1].fill_between(t, 0, 1, where=alarm > 0.5, color="C3", alpha=0.12,
                     transform=axes[1].get_xaxis_transform(), label="switch on")
axes[1].set_ylabel("mm")
axes[1].legend(fontsize=8)
axes[2].plot(t, r - ytrue, "C0")
axes[2].set_ylabel("y_r - x (mm)")
axes[2].set_xlabel("time (s)")
fig.suptitle("SFTC loop built with ct.interconnect")
fig.tight_layout()
print(f"max |y_r - x| on [0.2, 15] s: {np.abs(r - ytrue)[t >= 0.2].max():.4f} mm")

# %%
# :func:`sftc.ftc_interconnect` builds the same loop in one call (it also exposes
# ``r[k]``, ``xhat[i]`` and ``u[0]``).
print(sftc.ftc_interconnect(plant, obs, PAPER_GAINS, threshold=THRESHOLD).output_labels)

# %%
# Cross-check with sftc's batch simulator
# ---------------------------------------
# :func:`sftc.simulate.simulate_closed_loop` runs the same loop (same threshold, same
# residual), vectorised across runs and far faster:
from sftc.simulate import LinearPlant, simulate_closed_loop

lp = LinearPlant(ct.ss(A, B, C2, 0, dt=Ts), Dd=[[0], [0], [1]])
sig = simulate_closed_loop(lp, obs, PAPER_GAINS, timepts=t, reference=r, fault=s,
                           Fs=[[1], [0]], initial_state=[1.5, 0, 0], threshold=THRESHOLD)
diff = np.abs(sig.position[0] - ytrue).max()
print(f"max |position(interconnect) - position(simulate_closed_loop)| = {diff:.2e} mm")

plt.show()
