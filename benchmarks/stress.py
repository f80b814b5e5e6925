"""Stress campaigns of the physical MMP plant: does every run complete?

Runs :class:`sftc.campaign.Campaign` on the two configurations of the physical plant
(``dual-sensor``, ``paper-mismatch``), with compensation (``uio``) and without
(``none``), every fault kind of the library plus 2-mm sensor steps of both signs (a bias
fault from rest: the PID's derivative term kicks the pump by ``K_d 2 mm / T_s``), under
the paper's random load ``d_k = a U[0, 1)`` (a kN per unit on the plant) at several
amplitudes ``a`` up to the relief force of the head side (``p_set A_h`` = 9.1 kN), and
reports per amplitude and fault the failed runs and the integrator's step-size retries
(sub-steps halved because Newton did not converge, :func:`sftc.plants.mmp.mmp_step`):

    python benchmarks/stress.py [--seeds 20] [--amplitudes 0.0045,3,6,9.1]
                                [--t-final 4] [--substeps 8] [--estimators uio,none]
                                [--json FILE] [--results FILE]

``--estimators ekf-nl,ukf-nl`` stresses the filters on the plant's model instead (their
model's own sub-steps and refinements are not counted as the plant's retries).

The totals and rows go to ``benchmarks/results/stress.json`` (with the machine;
``--results``). Runs are simulated in this process (the retry counters live in the plants of the
campaign's configurations). The defaults take about 10 minutes on one idle core. The
small version of this campaign is the test ``tests/test_mmp_plant.py::
test_stress_campaign_completes``.
"""

import argparse
import json
import os
import sys
import time

from sftc.campaign import DEFAULT_FAULTS, Campaign, FaultSpec, configuration, run_campaign

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import _results  # noqa: E402

CONFIGS = ("dual-sensor", "paper-mismatch")
ESTIMATORS = ("uio", "none")
STEPS = (FaultSpec("step+2mm", "bias", {"magnitude": 2.0}),
         FaultSpec("step-2mm", "bias", {"magnitude": -2.0}))


def faults():
    """Every fault kind of the library and the two 2-mm sensor steps."""
    return tuple(FaultSpec(f, f) for f in DEFAULT_FAULTS) + STEPS


def _retries(substeps):
    # the plants of the configurations, which the campaign builds once per process (not
    # the copies that step the plant-model filters' models)
    return sum(configuration(c, substeps).plant.retries for c in CONFIGS)


def stress(seeds=20, amplitudes=(0.0045, 3.0, 6.0, 9.1), t_final=4.0, substeps=8,
           out=sys.stdout, estimators=ESTIMATORS):
    """Run the stress campaigns; return one row per (amplitude, fault)."""
    rows = []
    for a in amplitudes:
        for spec in faults():
            c = Campaign(configs=CONFIGS, estimators=tuple(estimators), faults=(spec,),
                         seeds=seeds, t_final=t_final, disturbance_amplitude=a,
                         substeps=substeps, batch_size=seeds)
            before, t0 = _retries(substeps), time.perf_counter()
            res = run_campaign(c, progress=False)
            wall = time.perf_counter() - t0
            failed = res.failures()
            steps = sum(int(r["n_steps"]) for r in res if r["status"] == "ok")
            row = {"amplitude": a, "fault": spec.name, "runs": len(res),
                   "failed": len(failed), "retries": _retries(substeps) - before,
                   "run_steps": steps, "wall_s": round(wall, 1),
                   "errors": [f"{r['config']} {r['estimator']} seed {r['seed']}: "
                              f"{r['error']}" for r in failed]}
            rows.append(row)
            print(f"a = {a:<7g} {spec.name:<13} {row['runs']:4d} runs, {row['failed']:3d} "
                  f"failed, {row['retries']:6d} retries ({wall:5.1f} s)", file=out,
                  flush=True)
            for e in row["errors"][:3]:
                print("    " + e, file=out)
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--amplitudes", default="0.0045,3,6,9.1",
                    help="load amplitudes a (kN), comma-separated")
    ap.add_argument("--t-final", type=float, default=4.0)
    ap.add_argument("--substeps", type=int, default=8)
    ap.add_argument("--estimators", default=",".join(ESTIMATORS),
                    help="estimators, comma-separated (default uio,none)")
    ap.add_argument("--json", help="also write the rows and the totals to this file")
    _results.add_argument(ap, "stress")
    args = ap.parse_args(argv)
    amplitudes = tuple(float(a) for a in args.amplitudes.split(","))
    t0 = time.perf_counter()
    estimators = tuple(e for e in args.estimators.split(",") if e)
    rows = stress(args.seeds, amplitudes, args.t_final, args.substeps, estimators=estimators)
    runs = sum(r["runs"] for r in rows)
    failed = sum(r["failed"] for r in rows)
    retries = sum(r["retries"] for r in rows)
    steps = sum(r["run_steps"] for r in rows)
    total = {"runs": runs, "failed": failed, "retries": retries,
             "retries_per_1000_run_steps": 1e3 * retries / max(steps, 1),
             "wall_s": round(time.perf_counter() - t0, 1), "seeds": args.seeds,
             "amplitudes": amplitudes, "t_final": args.t_final,
             "substeps": args.substeps, "configs": CONFIGS, "estimators": estimators,
             "faults": [f.name for f in faults()]}
    print(f"total: {runs} runs, {failed} failed, {retries} retries "
          f"({total['retries_per_1000_run_steps']:.3g} per 1000 run-steps), "
          f"{total['wall_s']:.0f} s")
    doc = _results.write(_results.path(args, argv, "stress"), {"total": total, "rows": rows})
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(doc, fh, indent=1, default=float)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
