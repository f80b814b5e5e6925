"""The cost of each estimator in ``sftc benchmark``, measured as a user runs it.

For each estimator X (uio, ekf, ukf, ekf-nl, ukf-nl), the wall time of

    sftc benchmark --runs 20 --estimators X --no-plots

over the wall time of the same command with ``--estimators none``: the same runs (the
plant, the PID and the faults) without an estimator. The ratio is 1 + the estimator's
cost in units of everything else the command does. Each command runs in a process of its
own, imports, configurations, campaign, report and cost table included.

The noise of a shared machine
-----------------------------

On the project's 2-core machines the same command's wall time moves by 10-50 % from one
minute to the next. CPU time moves with it, so it is the CPU's speed that changes, not the
scheduling. A run of this script therefore:

- runs every command once first, untimed, so that numba's on-disk caches and the
  operating system's file cache are warm;
- then runs ``--rounds`` rounds of the six commands, each round in its own order, drawn
  from a seeded generator, so that no estimator always runs next to another;
- reports for each estimator the ratio of every round (its wall over the same round's
  ``none``), their median, and the best-of ratio: the estimator's fastest round over
  ``none``'s fastest. Other load only ever adds time, so the fastest round is the least
  disturbed one, the rule :mod:`timeit`'s documentation gives.

``--repeats`` independent runs (default 3) are kept in
``benchmarks/results/estimator_ratios.json``; the README gives the range over them
(``benchmarks/figures.py``). :data:`GOALS` are the goals of the project's speed issue;
the script prints whether each statistic meets them and checks nothing else.

Usage: python benchmarks/estimator_ratios.py [--repeats 3] [--rounds 5] [--seeds 20]
                                             [--estimators uio,ekf,...] [--json FILE]
                                             [--results FILE]

About 6 minutes per repeat with the defaults on 2 cores.
"""

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import _results  # noqa: E402

#: the largest wall-time ratio to ``none`` each estimator may cost
GOALS = {"uio": 1.1, "ekf": 1.3, "ukf": 1.3, "ekf-nl": 2.0, "ukf-nl": 2.5}


def command(estimator, seeds, out):
    """The command line of one measurement (``sftc benchmark`` of this interpreter)."""
    return [sys.executable, "-m", "sftc.cli", "benchmark", "--runs", str(seeds),
            "--estimators", estimator, "--no-plots", "--out", out]


def timed(cmd):
    """``(wall s, CPU s)`` of ``cmd`` run to completion (CPU: user + system of the child);
    raises with the command's output if it fails."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stdout}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def measure(estimators, seeds, rounds, rng, where):
    """One repeat: ``rounds`` shuffled rounds of every command after a warm-up."""
    names = ["none", *estimators]
    cmds = {e: command(e, seeds, os.path.join(where, e)) for e in names}
    for e in names:  # warm-up, untimed
        timed(cmds[e])
    wall = {e: [] for e in names}
    cpu = {e: [] for e in names}
    for r in range(rounds):
        order = [names[i] for i in rng.permutation(len(names))]
        for e in order:
            w, c = timed(cmds[e])
            wall[e].append(w)
            cpu[e].append(c)
        print(f"round {r + 1}/{rounds}: "
              + ", ".join(f"{e} {wall[e][-1]:.2f} s" for e in names), flush=True)
    out = {"order": "shuffled per round", "wall_s": wall, "cpu_s": cpu,
           "ratio_rounds": {}, "ratio_median": {}, "ratio_best": {},
           "cpu_ratio_median": {}}
    for e in estimators:
        per = [w / n for w, n in zip(wall[e], wall["none"])]
        out["ratio_rounds"][e] = per
        out["ratio_median"][e] = statistics.median(per)
        out["ratio_best"][e] = min(wall[e]) / min(wall["none"])
        out["cpu_ratio_median"][e] = statistics.median(
            c / n for c, n in zip(cpu[e], cpu["none"]))
    return out


def report(run, estimators):
    print("| estimator | median ratio | best-of ratio | rounds | CPU-time median | goal |")
    print("|---|---|---|---|---|---|")
    for e in estimators:
        goal = GOALS.get(e)
        mark = "" if goal is None else (
            " (meets)" if run["ratio_median"][e] <= goal else " (ABOVE)")
        print(f"| {e} | {run['ratio_median'][e]:.2f}{mark} | {run['ratio_best'][e]:.2f} | "
              + " ".join(f"{x:.2f}" for x in run["ratio_rounds"][e])
              + f" | {run['cpu_ratio_median'][e]:.2f} | "
              + ("-" if goal is None else f"<= {goal}") + " |")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=3,
                    help="independent runs of the whole measurement (default 3; the "
                         "results file keeps each)")
    ap.add_argument("--rounds", type=int, default=5,
                    help="rounds of the six commands per repeat (default 5)")
    ap.add_argument("--seeds", type=int, default=20,
                    help="the --runs of sftc benchmark: seeds per fault (default 20)")
    ap.add_argument("--estimators", default=",".join(GOALS),
                    help="comma-separated estimators (default: " + ",".join(GOALS) + ")")
    ap.add_argument("--seed", type=int, default=0, help="seed of the rounds' orders")
    ap.add_argument("--json", metavar="FILE", help="also write the last repeat here")
    _results.add_argument(ap, "estimator_ratios")
    args = ap.parse_args(argv)
    for name in ("repeats", "rounds", "seeds"):
        if getattr(args, name) < 1:
            ap.error(f"--{name} must be a positive integer; found {getattr(args, name)}")
    estimators = [e for e in args.estimators.split(",") if e]
    from sftc.campaign import ESTIMATORS

    bad = [e for e in estimators if e not in ESTIMATORS or e == "none"]
    if bad or not estimators:
        ap.error(f"--estimators must name estimators of {', '.join(ESTIMATORS[:-1])}; "
                 f"found {args.estimators!r}")
    rng = np.random.default_rng(args.seed)
    runs = []
    with tempfile.TemporaryDirectory() as where:
        for i in range(args.repeats):
            print(f"\n## repeat {i + 1} of {args.repeats}", flush=True)
            runs.append(measure(estimators, args.seeds, args.rounds, rng, where))
            report(runs[-1], estimators)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(dict(runs[-1], machine=_results.machine()), fh, indent=1)
    _results.write(_results.path(args, argv, "estimator_ratios"),
                   {"benchmark_command": " ".join(command("X", args.seeds, "DIR")[1:]),
                    "seeds": args.seeds, "rounds": args.rounds, "goals": GOALS,
                    "runs": runs})
    return runs[-1]


if __name__ == "__main__":
    main()
