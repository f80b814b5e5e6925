"""The cost of a whole campaign with every estimator, against the plant alone.

Runs in-process, alternately (so that a change of machine load hits every campaign
alike), ``--reps`` times each, the campaign of ``sftc benchmark --runs N`` (its
defaults: dual-sensor and paper configurations, the seven faults, 4-s scenarios) with

- ``all``: every estimator of :data:`sftc.campaign.ESTIMATORS` (uio, ekf, ukf, ekf-nl,
  ukf-nl, none);
- ``linear``: uio, ekf, ukf, none (the estimators on the observer's linear model);
- ``none``: the loop without estimator (the plant, the PID and the fault alone);
- one campaign per estimator (``uio``, ``ekf``, ..., ``ukf-nl``): that estimator alone,
  the same runs as ``none`` with the estimator in the loop;

and prints / writes (``--json``)

- ``wall_s``: the best wall time of each campaign (``run_campaign`` only: no report, no
  plots, no cost table);
- ``ratio_all_vs_none``, ``ratio_linear_vs_none``: the wall-time ratios, the first being
  the performance goal "a whole campaign with all estimators at most 3x the campaign
  without" (a campaign with k estimators simulates k times as many runs, so k x is the
  floor);
- ``ratio_<estimator>_vs_none``: the campaign of one estimator over the plant's alone
  (the same runs): 1 + the estimator's own cost in units of the plant's;
- ``s_per_run``: wall time / number of runs of each campaign, and
  ``s_per_estimated_run_vs_plant``: the cost of a run with an estimator (all estimators
  but none) over the cost of a run of the plant alone, ``(wall_all - wall_none) /
  (runs_all - runs_none)`` over ``wall_none / runs_none``;
- ``us_per_run_step``: per configuration and estimator, the estimator's own time per run
  and step (the ``us_per_step`` of the results, the mean over the runs of the best
  repetition of ``all``), and ``batch_runs``, the sizes of the batches they ran in.

The numbers go to ``benchmarks/results/campaign_cost.json`` (with the machine;
``--results``).

Usage: python benchmarks/campaign_cost.py [--runs 10] [--reps 2] [--t-final 4]
                                          [--json FILE] [--results FILE]

About 5 minutes on 2 cores with the defaults (mostly the ``all`` campaign).
"""

import argparse
import json
import os
import sys
import time

import numpy as np

from sftc import campaign as cp

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import _results  # noqa: E402

CAMPAIGNS = {"all": cp.ESTIMATORS, "linear": ("uio", "ekf", "ukf", "none"),
             "none": ("none",), **{e: (e,) for e in cp.ESTIMATORS if e != "none"}}


def make(estimators, runs, t_final):
    return cp.Campaign(estimators=tuple(estimators), seeds=tuple(range(runs)),
                       t_final=t_final)


def warm_up():
    """Compile every kernel the campaigns use (numba caches them on disk)."""
    cp.run_campaign(cp.Campaign(estimators=cp.ESTIMATORS, faults=("bias", "stuck_at"),
                                seeds=2, t_final=0.05), progress=False)


def per_estimator(results):
    """{config: {estimator: mean us per run-step}} of the estimated runs."""
    out = {}
    for r in results:
        if r["estimator"] != "none" and r["status"] == "ok":
            out.setdefault(r["config"], {}).setdefault(r["estimator"], []).append(
                r["us_per_step"])
    return {c: {e: float(np.mean(v)) for e, v in d.items()} for c, d in out.items()}


def measure(runs, reps, t_final, names=tuple(CAMPAIGNS)):
    warm_up()
    walls = {n: [] for n in names}
    best = {}
    for _ in range(reps):
        for name in names:  # alternately
            c = make(CAMPAIGNS[name], runs, t_final)
            t0 = time.perf_counter()
            res = cp.run_campaign(c, progress=False)
            wall = time.perf_counter() - t0
            failed = sum(r["status"] != "ok" for r in res)
            if failed:
                raise RuntimeError(f"campaign {name!r}: {failed} runs failed")
            if not walls[name] or wall < min(walls[name]):
                best[name] = res
            walls[name].append(wall)
    n_runs = {n: len(best[n]) for n in names}
    wall = {n: min(walls[n]) for n in names}
    out = dict(runs_per_fault=runs, reps=reps, t_final=t_final, n_runs=n_runs, wall_s=wall,
               wall_s_all_reps=walls, s_per_run={n: wall[n] / n_runs[n] for n in names})
    if "none" in names:
        for n in names:
            if n != "none":
                out[f"ratio_{n}_vs_none"] = wall[n] / wall["none"]
        if "all" in names:
            extra = (wall["all"] - wall["none"]) / (n_runs["all"] - n_runs["none"])
            out["s_per_estimated_run_vs_plant"] = extra / out["s_per_run"]["none"]
    if "all" in names:
        out["us_per_run_step"] = per_estimator(best["all"])
        # the batches the runs were simulated in (a task spans the faults)
        out["batch_runs"] = sorted({int(r["batch_size"]) for r in best["all"]})
    return out


def table(out):
    lines = ["| campaign | runs | wall [s] (best) | all reps [s] | s per run | vs none |",
             "|---|---|---|---|---|---|"]
    for n, w in out["wall_s"].items():
        reps = ", ".join(f"{v:.1f}" for v in out["wall_s_all_reps"][n])
        ratio = out.get(f"ratio_{n}_vs_none", 1.0 if n == "none" else float("nan"))
        lines.append(f"| {n} | {out['n_runs'][n]} | {w:.1f} | {reps} | "
                     f"{out['s_per_run'][n] * 1e3:.1f} ms | {ratio:.2f}x |")
    if "s_per_estimated_run_vs_plant" in out:
        lines.append("")
        lines.append("a run with an estimator costs "
                     f"{out['s_per_estimated_run_vs_plant']:.2f}x a run of the plant alone "
                     "(mean over the estimators)")
    if "us_per_run_step" in out:
        ests = sorted({e for d in out["us_per_run_step"].values() for e in d},
                      key=list(cp.ESTIMATORS).index)
        lines += ["", "| config | " + " | ".join(ests) + " |",
                  "|---|" + "---|" * len(ests)]
        for c, d in out["us_per_run_step"].items():
            lines.append(f"| {c} | " + " | ".join(f"{d.get(e, float('nan')):.1f}"
                                                  for e in ests) + " |")
        lines.append("(estimator us per run and step, from the results of `all`)")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=10, help="seeds per fault (default 10)")
    ap.add_argument("--reps", type=int, default=2, help="repetitions of each campaign")
    ap.add_argument("--t-final", type=float, default=4.0, help="run length, s (default 4)")
    ap.add_argument("--json", help="also write the numbers to this file")
    _results.add_argument(ap, "campaign_cost")
    args = ap.parse_args(argv)
    out = measure(args.runs, args.reps, args.t_final)
    print(table(out))
    doc = _results.write(_results.path(args, argv, "campaign_cost"), out)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(doc, fh, indent=2)
    return out


if __name__ == "__main__":
    main()
