"""Regenerate the triplex campaign of docs/benchmarks.rst (fault isolation).

Runs the ``triplex`` configuration (physical MMP, three noisy position sensors, the
fault on a sensor drawn per seed, :func:`sftc.campaign.faulty_sensor`) with the UIO
bank (``uio-bank``) and without estimator (``none``) over the fault library, a
fault-free fault (``none``: no fault at all, for the false-alarm rate) and a small bias
of 2 noise std (``small-bias``, for the ROC), 20 seeds, 4-s scenarios, the paper's
disturbance, 2 um noise; writes

- ``<out>/triplex_campaign.md``: the isolation table (isolated correctly, isolation
  accuracy, time to isolate, measured false-alarm rate against its target) and the
  campaign table, included by docs/benchmarks.rst;
- ``<out>/triplex_campaign.csv`` (per run) and ``.json`` (summary);
- ``<static>/benchmark_roc.png``: the ROC of the bank's test on the ``small-bias`` runs
  (:func:`sftc.benchmark.bank_roc`: detection within 0.1 s against the false-alarm
  rate, over thresholds, from the recorded statistics of that one set of runs).

    python benchmarks/triplex_campaign.py [--out docs/results] [--static docs/_static]
                                          [--runs 20]

The runs, failures and the wall time go to ``benchmarks/results/triplex_campaign.json``
(with the machine; ``--results``). In-process (the fault-free fault is a function of
this script), about 3 minutes on one core.
"""

import argparse
import os
import sys
import time

import numpy as np

from sftc import campaign as cp
from sftc.benchmark import write_roc
from sftc.faults import FaultSignal

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import _results  # noqa: E402


def no_fault(timepts, seed):
    """No fault at all (fault-free runs: the false-alarm rate of the bank)."""
    return FaultSignal(np.zeros_like(timepts), [], kind="none")


#: 2 noise std (2 um): small enough that the test's threshold trades detection for
#: false alarms
SMALL_BIAS = cp.FaultSpec("small-bias", "bias", {"magnitude": 0.004})


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", default=os.path.join("docs", "results"))
    p.add_argument("--static", default=os.path.join("docs", "_static"))
    p.add_argument("--runs", type=int, default=20)
    _results.add_argument(p, "triplex_campaign")
    args = p.parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    os.makedirs(args.static, exist_ok=True)
    c = cp.Campaign(configs=("triplex",), estimators=("uio-bank", "none"),
                    faults=cp.DEFAULT_FAULTS + (SMALL_BIAS, cp.FaultSpec("none", no_fault)),
                    seeds=args.runs, t_final=4.0)
    t0 = time.perf_counter()
    res = cp.run_campaign(c, progress=False)
    wall = time.perf_counter() - t0
    summary = res.summary()
    sensors = np.bincount([cp.faulty_sensor(s) for s in c.seeds], minlength=3)
    text = [
        f"Campaign `triplex`: {len(res)} runs, {len(res.failures())} failed, {wall:.0f} s "
        f"wall in-process; {len(c.seeds)} seeds, {c.t_final:g}-s scenarios, disturbance "
        f"on, {c.measurement_noise * 1e3:g} um noise per sensor; the fault lands on "
        f"sensors 0 / 1 / 2 in {sensors[0]} / {sensors[1]} / {sensors[2]} of the seeds.",
        "", "Isolation (`uio-bank`):", "", cp.isolation_table(summary), "",
        "Isolated correctly: runs whose hypothesis named most often (among the samples "
        "naming one) while the fault is nonzero is the faulty sensor; isolation "
        "accuracy: share of the samples with a nonzero fault (after the onset) at which the bank names the faulty sensor; time "
        "to isolate: from the onset to the first sample naming it (over the runs that "
        "isolate it); false alarms: the bank's alarms on the fault-free samples after "
        "0.2 s (and 0.1 s after each fault interval), against the bank's false-alarm "
        "probability per sample (target). Fault `none`: no fault at all; `small-bias`: "
        "a bias of 4 um (2 noise std).", "", "All metrics:", "", res.markdown(), ""]
    for r in res.failures():
        text.append(f"failed: {r['config']} {r['estimator']} {r['fault']} seed "
                    f"{r['seed']}: {r['error']}")
    path = os.path.join(args.out, "triplex_campaign.md")
    with open(path, "w") as fh:
        fh.write("\n".join(text) + "\n")
    res.to_csv(os.path.join(args.out, "triplex_campaign.csv"))
    cp.write_json(res, os.path.join(args.out, "triplex_campaign.json"), campaign=c,
                  extra={"wall_s": wall, "runs": []})  # the runs are in the CSV file
    print(open(path).read())
    print("wrote", write_roc(c, os.path.join(args.static, "benchmark_roc.png"),
                             fault="small-bias"))
    _results.write(_results.path(args, argv, "triplex_campaign"), {
        "runs": len(res), "failed": len(res.failures()), "wall_s": wall, "seeds": args.runs,
        "faulty_sensor_counts": sensors.tolist(),
        "summary": os.path.join(args.out, "triplex_campaign.json")})
    return 0


if __name__ == "__main__":
    sys.exit(main())
