"""
Isolate an unknown faulty sensor on the triplex MMP
===================================================

Two identical position sensors cannot tell which of them is biased: a constant bias on
one equals the piston having moved (the position integrates the velocity, a mode of A at
z = 1) plus an opposite bias on the other. :func:`sftc.isolability` says so from the
structure of the model, before anything is simulated. Three sensors can: a biased one
disagrees with the two others, which no common motion explains.

We then run the physical MMP with three noisy sensors (2 um), put the paper's fault (58)
on one of them, unknown to the observers, and let a :class:`sftc.UIOBank` (one certified
UIO per sensor, chi2 test at a bank false-alarm rate of 1e-3 per sample) isolate it; the
loop subtracts the isolated hypothesis' fault estimate. The first four seconds of the
paper's scenario (the fault starts at 2.945 s).
"""

# %%
# What isolability says of two and of three sensors
# --------------------------------------------------
import matplotlib.pyplot as plt
import numpy as np

import sftc
from sftc.casestudy import dual_sensor_model
from sftc.pid import PAPER_GAINS
from sftc.casestudy.scenario import paper_scenario
from sftc.simulate import simulate_closed_loop
from sftc.casestudy.triplex import NOISE_STD, build_triplex, triplex_model

two, Dd = dual_sensor_model()
print(sftc.isolability(two, Dd=Dd))
three, _ = triplex_model()
print(sftc.isolability(three, Dd=Dd))

# %%
# The bank and the closed loop
# ----------------------------
# ``build_triplex`` designs the three members (each certified by :func:`sftc.design_uio`)
# and configures the chi2 test on the noise model. The loop runs with ``threshold=0`` so
# that the bank's test alone switches the compensation.
cfg = build_triplex()
bank = cfg.observer
print(bank)
print(bank.note_)

sc = paper_scenario()
T = 4000
t, ref, s = sc.timepts[:T], sc.reference()[:T], sc.fault()[:T]
faulty = 1                      # the bank is not told
rng = np.random.default_rng(0)
noise = NOISE_STD * rng.standard_normal((2, 3, T))
sig = simulate_closed_loop(cfg.plant, bank, PAPER_GAINS, timepts=t, reference=ref,
                           fault=s, Fs=np.eye(3)[:, [faulty]], noise=noise,
                           sftc=[False, True], threshold=0.0, feedback=faulty,
                           initial_state=cfg.plant.initial)
nz = np.abs(sig.shat) > 0
isolated = np.where(nz.any(axis=1), np.argmax(nz, axis=1), -1)
onset = t[np.flatnonzero(s)[0]]
first = t[np.flatnonzero((isolated[1] == faulty) & (t >= onset))[0]] - onset
print(f"fault on sensor {faulty}; isolated {first * 1e3:.0f} ms after the onset; "
      f"share of faulty samples isolated correctly: "
      f"{np.mean(isolated[1][s != 0] == faulty):.4f}")

# %%
# Position, decision and fault estimate
# -------------------------------------
fig, ax = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
ax[0].plot(t, ref, "k:", label="reference")
ax[0].plot(t, sig.position[0], label="without SFTC")
ax[0].plot(t, sig.position[1], label="with the bank")
ax[0].set_ylabel("position [mm]")
ax[0].legend(loc="lower left")
ax[1].step(t, isolated[1], where="post")
ax[1].set_yticks([-1, 0, 1, 2], ["none", "0", "1", "2"])
ax[1].set_ylabel("isolated sensor")
ax[2].plot(t, s, "k", label="fault (58)")
ax[2].plot(t, sig.shat[1, faulty], "--", label="estimate of the isolated hypothesis")
ax[2].set_ylabel("fault [mm]")
ax[2].set_xlabel("time [s]")
ax[2].legend(loc="upper left")
fig.tight_layout()
plt.show()
