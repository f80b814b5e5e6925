"""Certification rate, accepted status and time per design on every installed back-end.

Random well-posed Theorem 1 designs (seeded): a discrete-time plant with n = 1..5 states,
q = 1..2 sensor faults on p = q + 1..2 sensors (a redundant, fault-free combination of the
measurements, so the problem is well-posed), a random disk inside the unit disk that holds
the plant's spectrum radius scaled into it, with and without a disturbance. Every design
goes through :func:`sftc.design_uio` (diagnosis, scaling, certificate). A design counts as
certified when it returns an observer (which always carries a passed certificate); a
refusal (:class:`sftc.InfeasibleDesignError`) counts as not certified, with its status.

Writes ``benchmarks/results/backends.json`` (one row per back-end and solver, each with
the date, machine and package versions of its measurement; a run with ``--solvers``
replaces the rows it measured and keeps the others) and, from all its rows,
``docs/results/backends.md`` (included by the Solvers page of the documentation).

Every solve runs with the back-end's iteration limit and ``--time-limit`` seconds (CVXOPT has
no time limit: only its iteration limit applies). The files are rewritten after each
back-end, so an interrupted run keeps the back-ends it finished.

Usage: python benchmarks/backends.py [--designs N] [--seed S] [--time-limit S]
                                     [--solvers cvxpy/CLARABEL,picos/CVXOPT] [--out DIR]
                                     [--results FILE]
"""

import argparse
import collections
import json
import os
import statistics
import sys
import time
import warnings
from pathlib import Path

import control as ct
import numpy as np

import sftc
from sftc.lmi.backends import SOLVERS

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import _results  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


def random_design(rng):
    """One random well-posed request: (plant, Fs, Dd, region)."""
    n = int(rng.integers(1, 6))
    q = int(rng.integers(1, 3))
    p = q + int(rng.integers(1, 3))
    A = rng.standard_normal((n, n))
    A *= rng.uniform(0.2, 1.0) / np.max(np.abs(np.linalg.eigvals(A)))
    sys = ct.ss(A, rng.standard_normal((n, 1)), rng.standard_normal((p, n)), 0, dt=0.1)
    Fs = rng.standard_normal((p, q))
    Dd = rng.standard_normal((n, 1)) if rng.random() < 0.5 else None
    c = rng.uniform(-0.3, 0.3)
    region = sftc.Disk(c, rng.uniform(0.3, 0.95 - abs(c)))
    return sys, Fs, Dd, region


def installed():
    """(backend, solver) pairs whose packages import."""
    pairs = []
    for backend, solvers in SOLVERS.items():
        for solver in solvers:
            try:
                if backend == "picos":
                    import picos  # noqa: F401
                import cvxpy as cp
                if backend == "cvxpy" and solver not in cp.installed_solvers():
                    continue
                if solver == "CVXOPT":
                    import cvxopt  # noqa: F401
            except ImportError:
                continue
            pairs.append((backend, solver))
    return pairs


def run(n_designs, seed, time_limit=60.0, only=None, on_row=None):
    """Design the same ``n_designs`` random requests on every installed back-end (or
    those in ``only``); one row per back-end, passed to ``on_row(rows)`` as each
    finishes."""
    rng = np.random.default_rng(seed)
    requests = [random_design(rng) for _ in range(n_designs)]
    rows = []
    for backend, solver in installed():
        if only and f"{backend}/{solver}" not in only:
            continue
        statuses, refused, times = collections.Counter(), collections.Counter(), []
        warned = collections.Counter()
        ok = 0
        for plant, Fs, Dd, region in requests:
            t0 = time.perf_counter()
            # the solvers' notes are counted per class in the row, not hidden
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                try:
                    obs = sftc.design_uio(plant, Fs=Fs, Dd=Dd, region=region,
                                          backend=backend, solver=solver,
                                          time_limit=time_limit)
                except sftc.InfeasibleDesignError as exc:
                    refused[str(exc.status).split(":")[0]] += 1
                else:
                    ok += obs.certificate.ok
                    statuses[obs.certificate.status] += 1
            warned.update(w.category.__name__ for w in caught)
            times.append(time.perf_counter() - t0)
        rows.append({"backend": backend, "solver": solver, "designs": n_designs,
                     "seed": seed, "time_limit": time_limit,
                     "certified": ok, "accepted_status": dict(statuses),
                     "refused_status": dict(refused), "warnings": dict(warned),
                     "median_ms": 1e3 * statistics.median(times),
                     "max_ms": 1e3 * max(times), "elapsed_s": sum(times),
                     "machine": _results.machine()})
        print(f"{backend}/{solver}: {ok}/{n_designs} certified, "
              f"median {rows[-1]['median_ms']:.0f} ms", flush=True)
        if on_row is not None:
            on_row(rows)
    return rows


def markdown(rows):
    """The table of docs/results/backends.md, from the rows of the results file."""
    def counts(d):
        return ", ".join(f"{k} {v}" for k, v in sorted(d.items())) or "-"

    def when(r):
        m = r.get("machine") or {}
        return (f"{m['date'][:10]}, Python {m['python']}, {m['cpu_count']} cpus"
                if m else r.get("measured", "?"))

    lines = [
        "| back-end / solver | certified | status of the accepted solves | refused (status) "
        "| median / max time per design |",
        "|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['backend']} / {r['solver']} | {r['certified']} of {r['designs']} "
            f"| {counts(r['accepted_status'])} | {counts(r['refused_status'])} "
            f"| {r['median_ms']:.0f} / {r['max_ms']:.0f} ms |")
    runs = collections.OrderedDict()
    for r in rows:
        key = (r["designs"], r["seed"], r["time_limit"], when(r))
        runs.setdefault(key, []).append(f"{r['backend']}/{r['solver']}")
    lines.append("")
    for (designs, seed, limit, date), names in runs.items():
        lines.append(f"- {', '.join(names)}: {designs} random designs, seed {seed}, a time "
                     f"limit of {limit:g} s per solve; measured {date}.")
    lines += ["", "Measured on a shared machine (`python benchmarks/backends.py`; times vary "
              "with the load, rates do not); the rows are in `benchmarks/results/"
              "backends.json`."]
    return "\n".join(lines) + "\n"


def merge(old, new):
    """The rows of ``old`` with those of ``new`` replacing the same back-end/solver, in
    the order of :data:`sftc.lmi.backends.SOLVERS`."""
    order = [(b, s) for b, ss in SOLVERS.items() for s in ss]
    by = {(r["backend"], r["solver"]): r for r in old}
    by.update({(r["backend"], r["solver"]): r for r in new})
    return [by[k] for k in sorted(by, key=lambda k: order.index(k) if k in order else 99)]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--designs", type=int, default=300)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--time-limit", type=float, default=60.0,
                    help="seconds per solve (default 60, the back-ends' default)")
    ap.add_argument("--solvers", default="",
                    help="comma-separated backend/solver pairs (default: every installed)")
    ap.add_argument("--out", default=str(ROOT / "docs" / "results"),
                    help="directory of backends.md (default docs/results)")
    _results.add_argument(ap, "backends")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    only = {s.strip() for s in args.solvers.split(",") if s.strip()}
    file = _results.path(args, argv, "backends")
    old = json.loads(Path(file).read_text())["rows"] if file and os.path.exists(file) else []

    def write(rows):
        rows = merge(old, rows)
        _results.write(file, {"rows": rows})
        (out / "backends.md").write_text(markdown(rows))

    rows = run(args.designs, args.seed, args.time_limit, only, on_row=write)
    write(rows)
    print((out / "backends.md").read_text())


if __name__ == "__main__":
    main()
