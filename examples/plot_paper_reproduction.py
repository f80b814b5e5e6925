"""
The paper reproduction
======================

The ``paper`` configuration of ``sftc reproduce``: the paper's printed model :math:`A_k`
(with the input in the position row, :math:`B = [T_sK_v, 0, 0]^T`), one position sensor,
the paper's printed observer gain :math:`L_1`, the exact model and a known initial state:
what the paper simulated. The scenario is the paper's: reference (57), sensor fault (58),
disturbance :math:`d_k = 0.0045\\,U[0, 1)`, :math:`T_s` = 1 ms, 15 s, PID
:math:`K_p = 1.536`, :math:`K_i = 1.32`, :math:`K_d = 0.0015`.

The observer is **not certified** (its :math:`F` keeps the eigenvalue 1,
:ref:`theory-ill-posed`): it is an open-loop copy of the model, which is why it
reproduces the fault exactly here and nowhere else (compare
:ref:`sphx_glr_auto_examples_plot_mmp_physical.py`). The tables are printed exactly as
``sftc reproduce --configs paper`` prints them; the :doc:`/casestudy` page shows them
beside the paper's Tables 2 and 3.
"""

# %%
# Run the configuration
# ---------------------
# :func:`sftc.casestudy.run_case_study` simulates the six runs of the configuration in
# one vectorised batch: with and without SFTC, :math:`d = 0` and with :math:`d`, and two
# fault-free runs for the ``fault_rejection`` ratio.
import matplotlib.pyplot as plt
import numpy as np

from sftc.casestudy import reproduce
from sftc.casestudy import run_case_study

results = run_case_study(["paper"])
res = results["paper"]
print("certified observer:", res["config"]["certified"])
for note in res["config"]["notes"]:
    print(note)

# %%
# Tables 2 and 3
# --------------
# e_ckmax (60) and the performance (61) taken literally, beside the paper's values, and
# the meaningful numbers: ``max abs err`` and ``rms err`` are :math:`|y_r - x|`, the true
# tracking error in mm; ``fault_rejection`` is
# :math:`\max|x_{\mathrm{sftc}} - x_{\text{fault-free}}| / \max|s|` (1: the fault goes
# straight into the position, 0: removed).
print(reproduce.tables(results))

# sphinx_gallery_start_ignore
# (hidden in the rendered page) hand the numbers to the case-study page of the docs
import json
import os

if os.environ.get("SFTC_DOCS_ARTIFACTS"):
    with open(os.path.join(os.environ["SFTC_DOCS_ARTIFACTS"],
                           "reproduction-paper.json"), "w") as fh:
        json.dump(reproduce.to_json(results), fh, default=float)
# sphinx_gallery_end_ignore

# %%
# Figures 3-8
# -----------
# The runs of the batch, by (SFTC, disturbance):
sig, t, s, ref = res["signals"], res["timepts"], res["fault"], res["reference"]
run = {(c["sftc"], c["disturbance"]): c["run"] for c in res["cases"]}
cases = [(False, False), (False, True), (True, False), (True, True)]


def title(on, dd):
    return f"{'with' if on else 'without'} SFTC, d {'on' if dd else '= 0'}"


# %%
# Position response and its estimate (the paper's Figures 3 and 5):
fig, axes = plt.subplots(2, 2, sharex=True, sharey=True, figsize=(9, 5.5))
for ax, (on, dd) in zip(axes.T.ravel(), cases):
    i = run[(on, dd)]
    ax.plot(t, ref, "k:", lw=1, label="reference (57)")
    ax.plot(t, sig.feedback[i], "C7", lw=0.8, label="PID feedback")
    ax.plot(t, sig.position[i], "C0", label="position")
    ax.plot(t, res["position_estimate"][i], "C1--", lw=1, label="estimate")
    ax.set_title(title(on, dd), fontsize=9)
axes[0, 0].legend(fontsize=7, loc="upper left")
for ax in axes[:, 0]:
    ax.set_ylabel("mm")
for ax in axes[1]:
    ax.set_xlabel("time (s)")
fig.suptitle("paper: position response and its estimate (Figures 3 and 5)")
fig.tight_layout()

# %%
# Sensor fault and its estimate (Figures 4 and 6):
fig, axes = plt.subplots(2, 2, sharex=True, sharey=True, figsize=(9, 5.5))
for ax, (on, dd) in zip(axes.T.ravel(), cases):
    i = run[(on, dd)]
    ax.plot(t, s, "k", lw=1, label="fault (58)")
    ax.plot(t, sig.shat[i, 0], "C3--", lw=1, label="estimate")
    ax.set_title(title(on, dd), fontsize=9)
axes[0, 0].legend(fontsize=7, loc="upper left")
for ax in axes[1]:
    ax.set_xlabel("time (s)")
fig.suptitle("paper: sensor fault and its estimate (Figures 4 and 6)")
fig.tight_layout()

# %%
# Control error (59) :math:`y_r - y_{ck}` and the true tracking error :math:`y_r - x`
# (Figures 7 and 8):
fig, axes = plt.subplots(2, 2, sharex=True, figsize=(9, 5.5))
for ax, (on, dd) in zip(axes.T.ravel(), cases):
    i = run[(on, dd)]
    ax.plot(t, ref - sig.feedback[i], "C7", lw=0.8, label="e_ck (59)")
    ax.plot(t, ref - sig.position[i], "C0", lw=1, label="y_r - x")
    ax.set_title(title(on, dd), fontsize=9)
axes[0, 0].legend(fontsize=7)
for ax in axes[1]:
    ax.set_xlabel("time (s)")
fig.suptitle("paper: control error (Figures 7 and 8)")
fig.tight_layout()

# %%
# The estimate drifts with the disturbance
# ----------------------------------------
# With :math:`d` on, the open-loop observer's fault estimate drifts away from the fault:
i = run[(True, True)]
drift = sig.shat[i, 0] - s
print(f"fault-estimate error with d: max {np.abs(drift).max():.4f} mm at "
      f"t = {t[np.argmax(np.abs(drift))]:.2f} s")

plt.show()  # run as a script: show the figures (the gallery collects them)
