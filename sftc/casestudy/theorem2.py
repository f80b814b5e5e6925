"""Theorem 2 on the MMP: how nonlinear the physical plant is for the dual-sensor observer.

The dual-sensor configuration (:mod:`sftc.casestudy`) designs a linear UIO on the reduced
linearisation (x [mm], v [mm/s], F_net [N]) of the physical MMP. The physical model's
1-ms map, written in the same coordinates (deviations from the operating point, P_sum at
its operating value), is that linear model plus a remainder

.. math::

    \\phi(z, u) = T_3\\big(f_{1\\,\\mathrm{ms}}(x_{op} + T^{-1}[z; 0], u_{op} + u) - x_{op}\\big)
    - (A z + B u),

the nonlinearity (37) that Theorem 2 would have to cover. :func:`theorem2_analysis`
estimates its Lipschitz constant row by row with :func:`sftc.lipschitz_bound` over the
case study's envelope (the box of states and inputs the closed loop visits), asks the
feasibility report for the largest zeta that Theorem 2 certifies for this plant with each
structure, states the verdict, and, when a Lipschitz UIO certifies for the part of the
remainder near the operating point, runs it in the closed loop beside the linear one.
"""

import warnings

import numpy as np

__all__ = ["mmp_remainder", "theorem2_analysis", "theorem2_markdown"]

#: row names of the reduced model
ROWS = ("x", "v", "F_net")


def mmp_remainder(substeps=32):
    """The remainder phi(z, u) of the physical 1-ms map against the reduced model.

    Parameters
    ----------
    substeps : int
        Sub-steps of the physical integrator (more than the closed loop's default: the
        box corners are harsher than the trajectories).

    Returns
    -------
    phi : callable
        ``phi(z, u) -> (3,)`` in the reduced coordinates (z deviations, u the paper's
        input minus its operating value).
    sys, Dd : control.StateSpace, ndarray
        The reduced model and its disturbance matrix (:func:`sftc.casestudy.dual_sensor_model`).
    plant : MMPPlant
        The physical plant used.

    Examples
    --------
    At the operating point the remainder vanishes:

    >>> import numpy as np
    >>> phi, sys, Dd, plant = mmp_remainder()
    >>> bool(np.abs(phi(np.zeros(3), np.zeros(1))).max() < 1e-9)
    True
    """
    from .models import MMPPlant, dual_sensor_model

    plant = MMPPlant(nsensors=2, model="reduced", substeps=substeps)
    sys, Dd = dual_sensor_model(plant.params)
    A, B = np.asarray(sys.A), np.asarray(sys.B)
    T = plant.T
    Ti = np.linalg.inv(T)

    def phi(z, u):
        x = plant.x_op + Ti @ np.r_[np.asarray(z, float), 0.0]
        u0 = np.atleast_1d(np.asarray(u, float))
        xn = plant.step(x[None], np.array([plant.u_op + u0[0]]), np.zeros(1))[0]
        return (T @ (xn - plant.x_op))[:3] - A @ z - B @ u0

    return phi, sys, Dd, plant


def _envelope(signals, plant):
    """Box of reduced states and inputs visited by the closed-loop runs."""
    Z = np.einsum("ij,njt->nit", plant.T, signals.states - plant.x_op[None, :, None])[:, :3]
    U = signals.control - plant.u_op
    return Z.min(axis=(0, 2)), Z.max(axis=(0, 2)), np.array([[U.min()], [U.max()]])


def theorem2_analysis(signals=None, *, samples=48, seed=0, local_fraction=0.05,
                      closed_loop=True, steps=4):
    """Lipschitz constants of the MMP remainder, the largest certifiable zeta, a verdict.

    Parameters
    ----------
    signals : ClosedLoopSignals, optional
        Runs of the dual-sensor configuration with their ``states`` and ``control``
        (default: simulated here, :func:`sftc.casestudy.run_configuration`).
    samples, seed
        Of :func:`sftc.lipschitz_bound` (one local maximisation start).
    local_fraction : float
        Size of the box about the operating point, as a fraction of the envelope, on
        which the remainder is measured again ("the part of the nonlinearity near the
        operating point").
    closed_loop : bool
        When a Lipschitz UIO certifies for that part, simulate it in the case-study loop
        beside the linear UIO (about a minute).
    steps : int
        Bisection steps of the largest certifiable zeta (geometric, resolution
        ``10 ** (1 / 2 ** steps)``).

    Returns
    -------
    dict
        JSON-able: ``envelope``, ``lipschitz`` (per row and all rows, with the points),
        ``largest_certifiable`` (per structure), ``verdict``, ``local`` and, when run,
        ``closed_loop``.

    Examples
    --------
    Takes minutes (the physical model is stepped for every Jacobian); run by
    ``sftc reproduce``:

    >>> callable(theorem2_analysis)
    True
    """
    from ..design import UIODesignProblem
    from ..exceptions import CertificateWarning
    from ..lipschitz import lipschitz_bound
    from ..regions import Disk
    from .configurations import run_configuration
    from .models import DUAL_REGION

    phi, sys, Dd, plant = mmp_remainder()
    if signals is None:
        signals = run_configuration("dual-sensor")["signals"]
    lo, hi, ubox = _envelope(signals, plant)
    region = Disk(*DUAL_REGION)
    eye = np.eye(3)

    def bound(lower, upper, u, G=None):
        f = phi if G is None else (lambda z, uu: G @ (G.T @ phi(z, uu)))
        est = lipschitz_bound(f, lower, upper, u=u, G_phi=G, samples=samples,
                                   starts=1, seed=seed)
        return {"value": est.value, "x": est.x.tolist(), "u": est.u.tolist()}

    rows = {name: bound(lo, hi, ubox, eye[:, i:i + 1]) for i, name in enumerate(ROWS)}
    rows["all"] = bound(lo, hi, ubox)
    structures = {"unstructured": None, "G_phi = e_v": eye[:, 1:2],
                  "G_phi = e_F": eye[:, 2:3], "G_phi = [e_v, e_F]": eye[:, 1:3]}
    largest = {}
    with warnings.catch_warnings():
        # the structures are probes: those phi does not fit are warned about by the
        # design and sorted out below, so that warning (and only it) is expected here
        warnings.filterwarnings("ignore", message="phi's variations do NOT lie in range",
                                category=CertificateWarning)
        for name, G in structures.items():
            prob = UIODesignProblem(sys, Fs=[[1.0], [0.0]], Dd=Dd, lipschitz=10.0,
                                    nonlinearity=phi, G_phi=G)
            largest[name] = prob.largest_feasible_lipschitz(region, steps=steps)
    # a structure describes phi only when the rows it leaves out vanish; it must then
    # cover the constant of the rows it keeps (for two rows: the all-rows estimate)
    covered = {"unstructured": ROWS, "G_phi = e_v": ("v",), "G_phi = e_F": ("F_net",),
               "G_phi = [e_v, e_F]": ("v", "F_net")}
    scale = max(rows[r]["value"] for r in ROWS)
    valid = {k: all(rows[r]["value"] <= 1e-9 * scale for r in ROWS if r not in rows_)
             for k, rows_ in covered.items()}
    needed = {k: (rows[rows_[0]]["value"] if len(rows_) == 1 else rows["all"]["value"])
              for k, rows_ in covered.items()}
    fits = {k: bool(valid[k] and needed[k] < largest[k]) for k in covered}
    best = max(largest, key=largest.get)
    out = {
        "envelope": {"lower": lo.tolist(), "upper": hi.tolist(), "u": ubox.ravel().tolist()},
        "lipschitz": rows, "largest_certifiable": largest, "best_structure": best,
        "region": repr(region),
    }
    zmax = largest[best]
    measured = rows["all"]["value"]
    out["verdict"] = {
        "certified": any(fits.values()), "fits": fits, "describes_phi": valid,
        "measured_zeta": measured, "largest_zeta": zmax,
        "ratio": measured / zmax if zmax > 0 else float("inf"),
        "ratio_unstructured": (measured / largest["unstructured"]
                               if largest["unstructured"] > 0 else float("inf")),
        "dominant_row": max(ROWS, key=lambda r: rows[r]["value"]),
    }
    # the part of the nonlinearity near the operating point (z = 0, u = 0)
    c = np.zeros(3)
    half = np.minimum(hi, -lo) * local_fraction
    uhalf = np.minimum(ubox[1], -ubox[0]) * local_fraction
    local = bound(c - half, c + half, np.array([-uhalf, uhalf]))
    local["fraction"] = local_fraction
    local["certified_unstructured"] = bool(local["value"] < largest["unstructured"])
    out["local"] = local
    if closed_loop and local["certified_unstructured"]:
        phi_obs = mmp_remainder(substeps=plant.substeps // 4)[0]  # the observer's copy
        out["closed_loop"] = _closed_loop(phi_obs, sys, Dd, region, local["value"])
    return out


def _closed_loop(phi, sys, Dd, region, zeta):
    """Case-study loop (fault, disturbance, SFTC on) with the Lipschitz UIO and the
    linear UIO; metrics of :mod:`sftc.metrics`."""
    from .. import metrics
    from ..design import design_uio
    from ..metrics import PAPER_WINDOWS
    from ..pid import PAPER_GAINS
    from ..regions import Disk
    from ..simulate import simulate_closed_loop
    from .models import DUAL_REGION, THRESHOLD, MMPPlant
    from .scenario import paper_scenario

    lip = design_uio(sys, Fs=[[1.0], [0.0]], Dd=Dd, region=region, lipschitz=zeta,
                     nonlinearity=phi)
    lin = design_uio(sys, Fs=[[1.0], [0.0]], Dd=Dd, region=Disk(*DUAL_REGION))
    sc = paper_scenario(disturbance=True)
    t, ref, s, d = sc.timepts, sc.reference(), sc.fault(), sc.disturbance_signal()
    out = {"zeta": zeta, "lipschitz_certificate": lip.certificate.as_dict()}
    for name, obs in (("linear", lin), ("lipschitz", lip)):
        plant = MMPPlant(nsensors=2, model="reduced")
        sig = simulate_closed_loop(plant, obs, PAPER_GAINS, timepts=t, reference=ref,
                                   fault=s[None, None, :], Fs=[[1.0], [0.0]],
                                   disturbance=d[None, :], sftc=[True],
                                   threshold=THRESHOLD,
                                   initial_state=plant.initial_state(),
                                   record=("position", "shat"))
        mask = metrics.window_mask(t, 0.2, 15.0)
        wins = metrics.window_metrics(t, ref, sig.position[0], sig.position[0], s,
                                      sig.shat[0, 0], PAPER_WINDOWS)
        out[name] = {
            "fault_estimate_rmse": float(np.sqrt(np.mean((sig.shat[0, 0, mask] - s[mask]) ** 2))),
            "max_abs_error": [float(w["max_abs_error"]) for w in wins],
        }
    return out


def theorem2_markdown(res):
    """The ``theorem2`` section of the ``sftc reproduce`` report.

    Examples
    --------
    >>> res = {"lipschitz": {"x": {"value": 1e-3}, "v": {"value": 2.0},
    ...        "F_net": {"value": 30.0}, "all": {"value": 30.1}},
    ...        "largest_certifiable": {"unstructured": 0.08, "G_phi = e_F": 0.5},
    ...        "best_structure": "G_phi = e_F", "region": "Disk(center=0.5, radius=0.45)",
    ...        "envelope": {"lower": [-1, -2, -3], "upper": [1, 2, 3], "u": [-6, 6]},
    ...        "verdict": {"certified": False, "measured_zeta": 30.1, "largest_zeta": 0.5,
    ...                    "ratio": 60.2, "dominant_row": "F_net"},
    ...        "local": {"value": 0.02, "fraction": 0.05, "certified_unstructured": True}}
    >>> print(theorem2_markdown(res).splitlines()[0])
    ## Theorem 2 on the MMP (dual-sensor reduced model)
    """
    lip, big, ver = res["lipschitz"], res["largest_certifiable"], res["verdict"]
    env = res["envelope"]
    lines = [
        "## Theorem 2 on the MMP (dual-sensor reduced model)",
        "",
        "Remainder phi of the physical 1-ms map against the reduced linear model "
        "(x [mm], v [mm/s], F_net [N]), Lipschitz constants by `lipschitz_bound` (an "
        "estimate: a lower bound) over the case study's envelope "
        f"x in [{env['lower'][0]:.3g}, {env['upper'][0]:.3g}] mm, "
        f"v in [{env['lower'][1]:.3g}, {env['upper'][1]:.3g}] mm/s, "
        f"F_net in [{env['lower'][2]:.4g}, {env['upper'][2]:.4g}] N, "
        f"u in [{env['u'][0]:.3g}, {env['u'][1]:.3g}]:",
        "",
        "| row | zeta (measured) | found at (x, v, F_net; u) |",
        "|---|---|---|",
    ]

    def where(e):
        if "x" not in e:
            return ""
        return ", ".join(f"{v:.3g}" for v in e["x"]) + "; " + ", ".join(
            f"{v:.3g}" for v in e.get("u", []))

    lines += [f"| {r} | {lip[r]['value']:.3g} | {where(lip[r])} |"
              for r in ("x", "v", "F_net", "all")]
    lines += ["", f"Largest zeta that Theorem 2 certifies in {res['region']} (feasibility "
              "margin < 0, bisection):", "", "| structure | largest zeta |", "|---|---|"]
    lines += [f"| {k} | {v:.3g} |" for k, v in big.items()]
    others = ", ".join(f"{r} {lip[r]['value']:.2g}" for r in ("x", "v", "F_net"))
    ratio_u = ver.get("ratio_unstructured")
    verdict = ("certified" if ver["certified"] else
               f"NOT certifiable: the remainder's constant {ver['measured_zeta']:.3g} is "
               + (f"{ratio_u:.3g} times the largest unstructured certifiable zeta "
                  f"{big['unstructured']:.3g}; even the most favourable structure, "
                  if ratio_u is not None else "")
               + f"{res['best_structure']} (largest zeta {ver['largest_zeta']:.3g}), "
               f"falls short by a factor {ver['ratio']:.3g}, and a one-row structure would "
               f"also need the other rows to vanish ({others}). The {ver['dominant_row']} "
               "row dominates")
    lines += ["", f"**Verdict**: {verdict}."]
    loc = res["local"]
    lines.append(f"\nNear the operating point ({loc['fraction']:.0%} of the envelope) the "
                 f"remainder's constant is {loc['value']:.3g} (found at {where(loc)}): "
                 + ("a Lipschitz UIO certifies for that part (unstructured)."
                    if loc["certified_unstructured"] else "still not certifiable."))
    cl = res.get("closed_loop")
    if cl:
        lines += ["", "| observer (SFTC on, fault, d) | fault-estimate RMSE [mm] | max abs "
                  "error per window [mm] |", "|---|---|---|"]
        for name in ("linear", "lipschitz"):
            lines.append(f"| {name} | {cl[name]['fault_estimate_rmse']:.4g} | "
                         + ", ".join(f"{v:.4f}" for v in cl[name]["max_abs_error"]) + " |")
    return "\n".join(lines)


def main(prefix="docs/results/theorem2"):
    """Write ``<prefix>.json`` and ``<prefix>.md`` (the case-study page includes the
    Markdown): ``python -m sftc.casestudy.theorem2 [prefix]``, a few minutes.

    Examples
    --------
    >>> callable(main)
    True
    """
    import json

    res = theorem2_analysis()
    with open(prefix + ".json", "w") as fh:
        json.dump(res, fh, indent=1, default=float)
    with open(prefix + ".md", "w") as fh:
        fh.write("<!-- generated by python -m sftc.casestudy.theorem2; do not edit -->\n\n"
                 + theorem2_markdown(res) + "\n")
    return res


if __name__ == "__main__":  # pragma: no cover
    import sys

    main(*sys.argv[1:2])
