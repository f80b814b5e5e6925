"""Speed of the Kalman baselines with a user's nonlinearity: one call per batch or per run.

:class:`sftc.baselines.FaultEKF` / :class:`~sftc.baselines.FaultUKF` with
``nonlinearity=phi`` on the batched engine: ``vectorized=False`` calls ``phi`` once per
run (and, for the EKF, 2 n more times per run for the central-difference Jacobian), the
default ``vectorized=None`` finds on the first batch that ``phi`` takes the states as
columns and calls it once per batch. Before timing, the two are checked to give the same
estimates (1e-12 relative: elementwise numpy functions of an array and of its entries
differ by a few ulps at most). Both are timed side by side in the same run; the ratio
is what counts (the machines are shared).

Keys (``benchmarks/results/kalman_nonlinearity.json``): ``ekf_loop_vs_vectorized`` and
``ukf_loop_vs_vectorized`` (time with ``vectorized=False`` / time with the default), and
the microseconds per run-step of each.

Usage: python benchmarks/kalman_nonlinearity.py [--runs 100] [--steps 300] [--reps 3]
"""

import argparse
import os
import sys
import time

import control as ct
import numpy as np

from sftc.baselines import FaultEKF, FaultUKF

sys.path.insert(0, os.path.dirname(__file__))
import _results  # noqa: E402

FS = np.array([[1.0], [0.0]])


def plant():
    """A two-state plant with two sensors in its own units (dt = 0.05 s)."""
    return ct.ss([[0.95, 0.04], [-0.1, 0.9]], [[0.0], [0.05]], [[1.0, 0.0], [1.0, 0.2]], 0,
                 dt=0.05)


def phi(x, u):
    """A Lipschitz term written for one state; works on columns unchanged."""
    return np.array([0.02 * np.sin(x[1]), 0.05 * np.tanh(x[0]) * u[0]])


def run(est, Y, U):
    N = Y.shape[1]
    st = est.batch_start(N, np.zeros((N, est.nstates)), Y[0])
    out = np.empty((Y.shape[0], N, est.nstates))
    for k in range(Y.shape[0]):
        out[k] = est.batch_correct(st, Y[k])
        st = est.batch_advance(st, out[k], Y[k], U[k])
    return out


def best_of(fn, reps):
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def measure(N, T, reps, seed=0):
    rng = np.random.default_rng(seed)
    Y = 0.05 * rng.standard_normal((T, N, 2))
    Y[T // 2:, :, 0] += 0.3  # a bias on sensor 0
    U = rng.standard_normal((T, N, 1))
    out = {"runs": N, "steps": T}
    for cls, key in ((FaultEKF, "ekf"), (FaultUKF, "ukf")):
        make = lambda vec: cls(plant(), FS, noise_std=0.05, fault_rate=1.0,  # noqa: E731
                               nonlinearity=phi, vectorized=vec)
        loop, vec = make(False), make(None)
        a, b = run(loop, Y[:20], U[:20]), run(vec, Y[:20], U[:20])
        assert vec.vectorized is True, f"{key}: phi was not found vectorisable"
        dev = np.max(np.abs(a - b)) / np.max(np.abs(a))
        assert dev <= 1e-12, f"{key}: vectorised and looped phi disagree by {dev:.3g}"
        t_loop = best_of(lambda: run(loop, Y, U), reps)
        t_vec = best_of(lambda: run(vec, Y, U), reps)
        out[f"{key}_loop_vs_vectorized"] = t_loop / t_vec
        out[f"{key}_us_per_run_step_loop"] = t_loop / (N * T) * 1e6
        out[f"{key}_us_per_run_step_vectorized"] = t_vec / (N * T) * 1e6
        out[f"{key}_max_relative_deviation"] = float(dev)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=100, help="runs per batch (default 100)")
    ap.add_argument("--steps", type=int, default=300, help="samples (default 300)")
    ap.add_argument("--reps", type=int, default=3, help="repetitions, best kept (default 3)")
    _results.add_argument(ap, "kalman_nonlinearity")
    args = ap.parse_args(argv)
    out = measure(args.runs, args.steps, args.reps)
    for key in ("ekf", "ukf"):
        print(f"{key}: phi per run {out[f'{key}_us_per_run_step_loop']:.2f} us/run-step, "
              f"per batch {out[f'{key}_us_per_run_step_vectorized']:.2f} us/run-step: "
              f"{out[f'{key}_loop_vs_vectorized']:.1f}x")
    _results.write(_results.path(args, argv, "kalman_nonlinearity"), out)
    return out


if __name__ == "__main__":
    main()
