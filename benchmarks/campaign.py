"""Regenerate the campaign results of docs/results/benchmark.md.

Runs

1. the default campaign of ``sftc benchmark`` (:class:`sftc.campaign.Campaign` with its
   defaults: dual-sensor and paper configurations, UIO / EKF / UKF / EKF and UKF on
   the simulated plant's model (``ekf-nl``, ``ukf-nl``) / none, the seven
   faults of the library, 100 seeds, 4-s scenarios, the paper's disturbance, 2 um
   measurement noise) on two processes, and
2. the paper configuration as the paper simulated it (no measurement noise), UIO / EKF /
   none, 100 seeds,

and writes their Markdown tables, JSON summaries, per-run CSV files and the plots:

    python benchmarks/campaign.py [--out docs/results] [--static docs/_static]
                                  [--workers 2] [--runs 100] [--only default|noise-free]
                                  [--results DIR] [--results-file FILE]

The tables of docs/results/benchmark.md are copied from ``<out>/benchmark_default.md``
and ``<out>/benchmark_noise_free.md``; the plots go to
``<static>/benchmark_fault_rmse.png``, ``benchmark_detection_delay.png`` and
``benchmark_trajectories.png``. The runs, failures, wall times and the cost table of each
campaign go to ``benchmarks/results/campaign.json`` (with the machine;
``--results-file``);
the metrics are in ``<out>/benchmark_<name>.json``. About 3 minutes on 2 cores (the
default campaign 2.2).
"""

import argparse
import os
import shutil
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor

from sftc import campaign as cp
from sftc.benchmark import cost_table, write_plots

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import _results  # noqa: E402


def run(campaign, workers, results=None):
    kw = {}
    if results:  # durable: every finished task is on disk; rerunning resumes the file
        kw = dict(results=results, resume=os.path.exists(results), progress=True)
    t0 = time.perf_counter()
    if workers > 1:
        with ProcessPoolExecutor(max_workers=workers) as ex:
            res = cp.run_campaign(campaign, executor=ex, **kw)
    else:
        res = cp.run_campaign(campaign, **kw)
    return res, time.perf_counter() - t0


def report(name, campaign, res, wall, workers, out, with_cost=True):
    keys = sorted({r["campaign_key"] for r in res})
    text = [f"Campaign `{name}`: {len(res)} runs, {len(res.failures())} failed, "
            f"{wall:.0f} s wall on {workers} processes ({len(keys)} campaign keys, one "
            "per fault).", "", res.markdown()]
    cost = None
    if with_cost:
        md, cost = cost_table(campaign)
        text += ["", md]
    for r in res.failures():
        text.append(f"\nfailed: {r['config']} {r['estimator']} {r['fault']} seed "
                    f"{r['seed']}: {r['error']}")
    path = os.path.join(out, f"benchmark_{name}.md")
    with open(path, "w") as fh:
        fh.write("\n".join(text) + "\n")
    res.to_csv(os.path.join(out, f"benchmark_{name}.csv"))
    cp.write_json(res, os.path.join(out, f"benchmark_{name}.json"), campaign=campaign,
                  extra={"wall_s": wall, "workers": workers, "estimator_cost_us": cost,
                         "runs": []})  # the runs are in the CSV file
    print(open(path).read())
    return {"runs": len(res), "failed": len(res.failures()), "wall_s": wall,
            "workers": workers, "estimator_cost_us": cost,
            "summary": os.path.join(out, f"benchmark_{name}.json")}


def _jsonl(folder, name):
    if not folder:
        return None
    os.makedirs(folder, exist_ok=True)
    return os.path.join(folder, f"{name}.jsonl")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", default=os.path.join("docs", "results"))
    p.add_argument("--static", default=os.path.join("docs", "_static"))
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--runs", type=int, default=100)
    p.add_argument("--only", choices=("default", "noise-free"))
    p.add_argument("--results", metavar="DIR",
                   help="keep each campaign's runs in DIR/<name>.jsonl as they finish "
                   "(sftc.results); a rerun resumes them")
    _results.add_argument(p, "campaign", option="--results-file")
    args = p.parse_args(argv)
    measured = {}
    os.makedirs(args.out, exist_ok=True)
    os.makedirs(args.static, exist_ok=True)
    seeds = tuple(range(args.runs))
    if args.only in (None, "default"):
        c = cp.Campaign(seeds=seeds)
        res, wall = run(c, args.workers, _jsonl(args.results, "default"))
        measured["default"] = report("default", c, res, wall, args.workers, args.out)
        with tempfile.TemporaryDirectory() as tmp:
            for path in write_plots(res, c, tmp):
                shutil.copy(path, os.path.join(args.static,
                                               "benchmark_" + os.path.basename(path)))
    if args.only in (None, "noise-free"):
        c = cp.Campaign(configs=("paper",), estimators=("uio", "ekf", "none"), seeds=seeds,
                        measurement_noise=0.0)
        res, wall = run(c, args.workers, _jsonl(args.results, "noise_free"))
        measured["noise_free"] = report("noise_free", c, res, wall, args.workers, args.out,
                                        with_cost=False)
    _results.write(_results.path(args, argv, "campaign"), {"campaigns": measured})
    return 0


if __name__ == "__main__":
    sys.exit(main())
