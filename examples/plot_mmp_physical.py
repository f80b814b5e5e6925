"""
The physical actuator: the paper's observer against a certified one
===================================================================

The two physical configurations of ``sftc reproduce`` on the nonlinear MMP model of
:mod:`sftc.plants.mmp` (pump, chambers, valves, friction; eqs (1)-(11)):

``paper-mismatch``
    the paper's one-sensor observer and PID on the physical plant: the observer runs
    open loop on a model that is not the plant;
``dual-sensor``
    a second, healthy position sensor and an observer designed and **certified** by
    :func:`sftc.design_uio` on a reduced linearisation of the physical model.

Both run the paper's scenario (57)-(58), with and without SFTC, with and without the
disturbance; the two configurations are simulated in two parallel processes. The
:doc:`/casestudy` page shows these numbers beside the paper's.
"""

# %%
# Run both configurations
# -----------------------
import matplotlib.pyplot as plt
import numpy as np

from sftc.casestudy import reproduce
from sftc.casestudy import run_case_study

results = run_case_study(["paper-mismatch", "dual-sensor"], workers=2)
for name, res in results.items():
    print(f"{name}: certified observer = {res['config']['certified']}")
    for note in res["config"]["notes"]:
        print("   ", note)

# sphinx_gallery_start_ignore
# (hidden in the rendered page) hand the numbers to the case-study page of the docs
import json
import os

if os.environ.get("SFTC_DOCS_ARTIFACTS"):
    with open(os.path.join(os.environ["SFTC_DOCS_ARTIFACTS"],
                           "reproduction-physical.json"), "w") as fh:
        json.dump(reproduce.to_json(results), fh, default=float)
# sphinx_gallery_end_ignore

# %%
# Tables 2 and 3, as ``sftc reproduce`` prints them
# -------------------------------------------------
print(reproduce.tables(results))

# %%
# Position with SFTC and the disturbance
# --------------------------------------
# The paper's observer drifts on the physical plant, and so does the position it
# "compensates"; the certified dual-sensor observer keeps the fault out of the position.


def runs(res):
    return {(c["sftc"], c["disturbance"]): c["run"] for c in res["cases"]}


fig, axes = plt.subplots(2, 1, sharex=True, sharey=True, figsize=(8, 5.5))
for ax, name in zip(axes, ("paper-mismatch", "dual-sensor")):
    res = results[name]
    sig, t, ref = res["signals"], res["timepts"], res["reference"]
    i_on, i_off = runs(res)[(True, True)], runs(res)[(False, True)]
    ax.plot(t, ref, "k:", lw=1, label="reference (57)")
    ax.plot(t, sig.position[i_off], "C7", lw=0.8, label="without SFTC")
    ax.plot(t, sig.position[i_on], "C0", lw=1.2, label="with SFTC")
    ax.set_ylabel("position (mm)")
    ax.set_title(f"{name} ({'certified' if res['config']['certified'] else 'not certified'}"
                 " observer), d on", fontsize=9)
axes[0].legend(fontsize=8, loc="upper left")
axes[1].set_xlabel("time (s)")
fig.tight_layout()

# %%
# Fault estimates
# ---------------
fig, axes = plt.subplots(2, 1, sharex=True, figsize=(8, 5.5))
for ax, name in zip(axes, ("paper-mismatch", "dual-sensor")):
    res = results[name]
    sig, t, s = res["signals"], res["timepts"], res["fault"]
    i_on = runs(res)[(True, True)]
    ax.plot(t, s, "k", lw=1, label="fault (58)")
    ax.plot(t, sig.shat[i_on, 0], "C3--", lw=1, label="estimate (with SFTC, d on)")
    ax.set_ylabel("mm")
    ax.set_title(name, fontsize=9)
    err = sig.shat[i_on, 0] - s
    print(f"{name}: fault-estimate RMS error {np.sqrt(np.mean(err[t >= 0.2] ** 2)):.4f} mm")
axes[0].legend(fontsize=8, loc="upper left")
axes[1].set_xlabel("time (s)")
fig.tight_layout()

# %%
# Tracking error with SFTC
# ------------------------
fig, ax = plt.subplots(figsize=(8, 3.2))
for name, color in (("paper-mismatch", "C1"), ("dual-sensor", "C0")):
    res = results[name]
    sig, t, ref = res["signals"], res["timepts"], res["reference"]
    i_on = runs(res)[(True, True)]
    ax.plot(t, ref - sig.position[i_on], color, lw=1, label=name)
ax.set_xlabel("time (s)")
ax.set_ylabel("y_r - x (mm)")
ax.legend(fontsize=8)
ax.set_title("true tracking error with SFTC, d on", fontsize=9)
fig.tight_layout()

plt.show()  # run as a script: show the figures (the gallery collects them)
