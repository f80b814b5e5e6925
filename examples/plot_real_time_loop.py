"""
A real-time loop: control computed from the estimate at k
=========================================================

In a real controller the measurement ``y_k`` arrives first, the control ``u_k`` is
computed *from* the estimate at ``k``, and only then is ``u_k`` known. The observer's
real-time split follows that order:

1. ``est = obs.correct(y_k)``: the estimate at k (state, fault, residual) from ``y_k``
   alone, the second line of (19);
2. the control law uses ``est.xhat`` and ``est.shat``;
3. ``obs.predict(u_k)``: the observer advances to k+1, the first line of (19).

``correct`` then ``predict`` give the numbers of ``step(y_k, u_k)``; ``step`` needs
``u_k`` together with ``y_k``, which a loop closed on the estimate does not have.

The plant: a DC motor position loop with two encoders on the same shaft (radians, 1 ms).
Encoder 0 develops a bias of 0.2 rad at t = 1 s. The state feedback uses the UIO's
position and speed estimates, so the bias never reaches the loop.
"""

# %%
# Plant and certified observer
# ----------------------------
import control as ct
import matplotlib.pyplot as plt
import numpy as np

import sftc

Ts = 1e-3
P = ct.c2d(ct.ss([[0, 1], [0, -10]], [[0], [20]], [[1, 0], [1, 0]], 0), Ts)
obs = sftc.design_uio(P, Fs=[[1], [0]], region=sftc.Disk(0.6, 0.3))
print(obs.certificate)

# %%
# State feedback on the estimate at k
# -----------------------------------
# ``K`` places the loop's poles; ``kr`` makes the position track the reference.
K = ct.place(P.A, P.B, [0.97, 0.96])
kr = 1.0 / (P.C[0] @ np.linalg.solve(np.eye(2) - (P.A - P.B @ K), P.B))[0]
T = 3000
t = np.arange(T) * Ts
ref = np.where(t < 2.0, 1.0, 0.5)
bias = np.where(t >= 1.0, 0.2, 0.0)
rng = np.random.default_rng(0)

x = np.zeros(2)
obs.reset()
pos, fault_est, u_log = np.empty(T), np.empty(T), np.empty(T)
for k in range(T):
    y = P.C @ x + np.array([bias[k], 0.0]) + 1e-4 * rng.standard_normal(2)
    est = obs.correct(y)                        # the estimate at k, from y_k alone
    u = kr * ref[k] - K @ est.xhat              # u_k from the estimate at k
    obs.predict(u)                              # advance with u_k
    pos[k], fault_est[k], u_log[k] = x[0], est.shat[0], u[0]
    x = P.A @ x + P.B @ u

# %%
# The same loop closed on encoder 0 itself tracks the biased reading instead: its
# position ends 0.2 rad off. Here the position tracks the reference and the fault
# estimate is the bias.
print(f"position error at the end: {abs(pos[-1] - ref[-1]):.2e} rad; "
      f"fault estimate {fault_est[-1]:.4f} rad (bias 0.2)")

fig, axes = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
axes[0].plot(t, ref, "k--", label="reference")
axes[0].plot(t, pos, label="position (true)")
axes[0].set_ylabel("rad")
axes[0].legend()
axes[1].plot(t, bias, "k--", label="bias of encoder 0")
axes[1].plot(t, fault_est, label="shat (estimate at k)")
axes[1].set_xlabel("t (s)")
axes[1].set_ylabel("rad")
axes[1].legend()
fig.tight_layout()
plt.show()
