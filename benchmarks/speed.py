"""Speed of sftc's closed-loop simulation, estimators and design, as ratios.

Every ratio is measured side by side in the same run (the machines are shared and noisy;
absolute times drift, ratios hold). Before timing, the benchmark checks that the paths it
compares give the same numbers.

Keys written by ``--json FILE``:

- ``closed_loop_vs_python_control``: python-control's ``input_output_response`` of the
  paper closed loop built with ``ct.interconnect`` from sftc's I/O systems (plant,
  ``UnknownInputObserver.to_iosystem``, ``SensorFaultCompensator.to_iosystem``,
  ``PID.to_iosystem``), divided by sftc's ``simulate_closed_loop`` time (goal >= 1000);
- ``closed_loop_vs_numba_reference``: sftc's time divided by a hand-written numba loop of
  the same closed loop, both recording position and fault estimate (goal <= 1.3);
- ``campaign_ns_per_run_step``: a 1000-run closed-loop campaign, 15 s each, paper model
  (goal <= 100); the inputs are drawn before timing;
- ``observer_step_vs_filterpy_ekf``: filterpy EKF predict+update per step divided by
  sftc's observer cost per step on the same record (goal >= 100);
- ``observer_step_vs_filterpy_ekf_per_call``: the same filterpy step divided by one call
  of ``UnknownInputObserver.step(y, u)`` with 1-D float arrays, as a real-time loop calls
  it once per sample (goal >= 8);
- ``kalman_batch_vs_filterpy``: filterpy's EKF (one object per run, as the campaigns
  ran it) per run-step divided by sftc's batched EKF per run-step, 100 runs of the
  dual-sensor baseline through the batch interface (goal >= 20); also
  ``kalman_ukf_batch_vs_filterpy`` (the same for the UKF);
- ``design_vs_bare_cvxpy_refined``: ``design_uio`` (gamma refined to a 1 % bracket, the
  default) divided by a bare cvxpy+CLARABEL design of the same LMIs that refines gamma by
  the same search to the same bracket (like for like, goal <= 1.5);
  ``design_vs_bare_cvxpy_one_solve``: ``design_uio(..., gamma_rtol=None)`` (the first
  certified point) divided by one bare solve (goal <= 1.2); ``design_vs_bare_cvxpy``:
  the default design divided by one bare solve (not like for like; kept for comparison
  with earlier results); and the time per point of a 20-point region sweep
  (``benchmarks/design.py``).
- ``c_step_ns``: one ``NAME_step`` of the triplex bank with its chi2 test exported by
  ``sftc.export_c`` and compiled at -O2 (goal <= 300), timed in C over a record;
  ``c_step_vs_python_step``: ``bank.correct`` + ``bank.predict`` per sample divided by it
  (goal >= 20); ``c_state_bytes`` (``sizeof(NAME_state)``) and ``c_text_bytes`` (the
  object's ``.text``); absent without a C compiler.

Every run of the measurements is kept in ``benchmarks/results/speed.json`` (``--runs``
independent runs, default 3, with the machine and package versions); the README's
Performance table is generated from it (``benchmarks/figures.py``).

Usage: python benchmarks/speed.py [--runs 3] [--quick] [--json FILE] [--results FILE]
"""

import argparse
import json
import os
import statistics
import sys
import time

import control as ct
import numpy as np

import sftc
from sftc import casestudy
from sftc.detection import SensorFaultCompensator
from sftc.pid import PAPER_GAINS, PID
from sftc.casestudy.scenario import paper_scenario
from sftc.casestudy import THRESHOLD
from sftc.simulate import LinearPlant, simulate_closed_loop

sys.path.insert(0, os.path.dirname(__file__))
import _results  # noqa: E402
import design as design_bench  # noqa: E402


def best_of(fn, repeats):
    times = []
    out = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), statistics.median(times), out


# ------------------------------------------------------------------ the paper loop
def paper_inputs(N=1):
    cfg = casestudy.build_configuration("paper")
    sc = paper_scenario(disturbance=True)
    return cfg, sc


_INPUTS = {}


def loop_inputs(sc, N=1):
    """The inputs of :func:`sftc_loop` for N runs, made once (call it before timing: the
    seeded disturbances of 1000 runs take longer to draw than the runs to simulate)."""
    if N not in _INPUTS:
        _INPUTS[N] = (sc.reference(), sc.fault(), sc.disturbance_signal(N if N > 1 else None),
                      sc.timepts)
    return _INPUTS[N]


def sftc_loop(cfg, sc, N=1, record=None):
    """sftc's closed loop for N runs (seeded disturbances)."""
    R, S, D, t = loop_inputs(sc, N)
    return simulate_closed_loop(
        cfg.plant, cfg.observer, PAPER_GAINS, timepts=t, reference=R, fault=S,
        Fs=cfg.Fs, disturbance=D, initial_state=cfg.plant.initial, record=record,
        threshold=THRESHOLD)


CAMPAIGN_RECORD = ("position", "feedback", "shat", "alarm")  # what campaign metrics use


def python_control_loop(cfg, sc):
    plant, obs = cfg.plant, cfg.observer
    dt = 1e-3
    plant_io = ct.ss(plant.A, np.hstack([plant.B, plant.Dd, np.zeros((3, 1))]),
                     np.vstack([plant.C, plant.C]), [[0, 0, 1.0], [0, 0, 0]], dt=dt,
                     inputs=["u", "d", "s"], outputs=["y", "x"], name="plant")
    uio = obs.to_iosystem(name="uio")
    comp = SensorFaultCompensator(obs.Fs, obs.plant_C, threshold=THRESHOLD).to_iosystem(
        name="comp", dt=dt)
    pid = PID(dt=dt, **PAPER_GAINS).to_iosystem(name="pid")
    conns = [["uio.y[0]", "plant.y"], ["uio.u[0]", "pid.u[0]"], ["comp.y[0]", "plant.y"],
             ["pid.yc[0]", "comp.yc[0]"], ["plant.u", "pid.u[0]"]]
    conns += [[f"comp.xhat[{i}]", f"uio.xhat[{i}]"] for i in range(3)]
    conns += [["comp.shat[0]", "uio.shat[0]"]]
    loop = ct.interconnect([plant_io, uio, comp, pid], connections=conns,
                           inplist=["pid.y_r", "plant.d", "plant.s"],
                           outlist=["plant.x", "uio.shat[0]", "pid.u[0]"], dt=dt,
                           ignore_outputs=["comp.alarm", "uio.yhat[0]", "uio.r[0]"])
    x0 = np.concatenate([plant.initial, np.r_[plant.initial, 0.0] - obs.H[:, 0] * plant.initial[0],
                         np.zeros(4)])
    U = np.vstack([sc.reference(), sc.disturbance_signal(), sc.fault()])
    return loop, x0, U


def numba_reference_loop():
    """The same closed loop as one hand-written numba function (benchmark only)."""
    import numba

    @numba.njit(cache=False)
    def run(A, B, Dd, SA, L1, Cb, H, L, SB, thr, Kp, Ki, Kd, dt, R, S, D, x0, z0, pos, shat):
        T = R.shape[0]
        x = x0.copy(); z = z0.copy(); xh = np.empty(4); zn = np.empty(4); xn = np.empty(3)
        I = 0.0; ep = 0.0
        for k in range(T):
            y = x[0] + S[k]
            for a in range(4):
                xh[a] = z[a] + H[a, 0] * y
            r = y - xh[0]
            yc = y - xh[3] if abs(r) > thr else y
            pos[k] = x[0]; shat[k] = xh[3]
            e = R[k] - yc
            if k == 0:
                ep = e
            I = I + Ki * dt * e
            u = Kp * e + I + Kd * (e - ep) / dt
            ep = e
            cz = 0.0
            for b in range(4):
                cz += Cb[0, b] * z[b]
            for a in range(4):
                acc = 0.0
                for b in range(4):
                    acc += SA[a, b] * z[b]
                zn[a] = acc - L1[a, 0] * cz + SB[a, 0] * u + L[a, 0] * y
            for a in range(4):
                z[a] = zn[a]
            for a in range(3):
                acc = B[a, 0] * u + Dd[a, 0] * D[k]
                for b in range(3):
                    acc += A[a, b] * x[b]
                xn[a] = acc
            for a in range(3):
                x[a] = xn[a]
    return run


# ------------------------------------------------------------------ batched Kalman
def kalman_batch_section(out, reps):
    """filterpy's per-run EKF/UKF objects against sftc's batched equations (100 runs)."""
    from sftc.baselines import DEFAULT_FAULT_RATE, DEFAULT_RESOLUTION, FaultEKF, FaultUKF

    cfg = casestudy.build_configuration("dual-sensor")
    Dd = getattr(cfg.plant, "Dd", None)
    N = 100
    rng = np.random.default_rng(0)
    Tb = 1000
    Y = 0.002 * rng.standard_normal((Tb, N, 2))
    Y[Tb // 2:, :, 0] += 0.1  # a bias on sensor 0
    U = 0.01 * rng.standard_normal((Tb, N, 1))

    def run(est, T):
        st = est.batch_start(N, np.zeros((N, est.nstates)), Y[0])
        xs = []
        for k in range(T):
            xh = est.batch_correct(st, Y[k])
            xs.append(xh)
            st = est.batch_advance(st, xh, Y[k], U[k])
        return np.array(xs)

    for cls, key, Tf in ((FaultEKF, "kalman_batch_vs_filterpy", 300),
                         (FaultUKF, "kalman_ukf_batch_vs_filterpy", 100)):
        make = lambda engine: cls.from_observer(  # noqa: E731 (the case study's units)
            cfg.observer, Dd=Dd, noise_std=0.002, disturbance_rms=0.0026,
            fault_rate=DEFAULT_FAULT_RATE, resolution=DEFAULT_RESOLUTION, engine=engine)
        fast, ref = make("batched"), make("filterpy")
        dev = np.abs(run(fast, Tf) - run(ref, Tf)).max()  # also compiles the kernels
        assert dev < 1e-9, f"batched {cls.__name__} and filterpy disagree by {dev}"
        t_fast, _, _ = best_of(lambda: run(fast, Tb), reps)
        t_ref, _, _ = best_of(lambda: run(ref, Tf), 1 if reps <= 3 else 2)
        us_fast, us_ref = t_fast / (Tb * N) * 1e6, t_ref / (Tf * N) * 1e6
        out[key] = us_ref / us_fast
        name = key.replace("_vs_filterpy", "")
        out[f"{name}_us_per_run_step"] = us_fast
        out[f"{name}_filterpy_us_per_run_step"] = us_ref
        out[f"{name}_agreement"] = float(dev)


_C_HARNESS = """#include "{P}.h"
/* the benchmark's loop: NAME_step over a record (row k: sample k), in C */
void {P}_bench(long T, const {P}_real *Y, const {P}_real *U, {P}_state *s, {P}_output *o)
{{
    long k;
    for (k = 0; k < T; ++k) {{
        {P}_step(s, Y + k * {P}_NY, U + k * {P}_NU, o);
    }}
}}
"""


def c_block_section(out, reps):
    """``c_step_ns``, ``c_step_vs_python_step``, ``c_state_bytes``, ``c_text_bytes`` of
    the triplex bank exported as C (nothing without a C compiler)."""
    import ctypes
    import subprocess
    import tempfile

    from sftc.export.build import CFLAGS, CBlock, compile_block, find_compiler, text_size

    cc = find_compiler()
    if cc is None:
        print("C block: no C compiler (set CC); c_step_ns not measured")
        return None
    bank = casestudy.build_configuration("triplex").observer
    d = tempfile.mkdtemp(prefix="sftc-bench-c-")
    exp = sftc.export_c(bank, d, name="tpx")
    obj, so = compile_block(exp, cc=cc)
    harness = os.path.join(d, "bench.c")
    with open(harness, "w") as fh:
        fh.write(_C_HARNESS.format(P="tpx"))
    lib = os.path.join(d, "libbench.so")
    subprocess.run([*cc, *CFLAGS, "-fPIC", "-shared", harness, exp.source, "-o", lib],
                   check=True, timeout=120)
    blk = CBlock(exp, so)
    rng = np.random.default_rng(0)
    T = 200_000
    Y = np.ascontiguousarray(2e-3 * rng.standard_normal((T, 3)))
    Y[T // 2:, 1] += 0.3  # a fault half-way: the decisions change
    U = np.ascontiguousarray(0.01 * rng.standard_normal((T, 1)))
    out_c, _ = blk.run(Y[:2000].T, U[:2000].T)  # the step agrees with Python (checked)
    bank.reset()
    for k in range(2000):
        est = bank.correct(Y[k])
        bank.predict(U[k])
        assert est.isolated == out_c["isolated"][k]
    bench = ctypes.CDLL(lib).tpx_bench
    bench.argtypes = [ctypes.c_long] + [ctypes.c_void_p] * 4
    state, o = np.zeros(1, blk.state_dtype), np.zeros(1, blk.output_dtype)
    ctypes.CDLL(lib).tpx_init(ctypes.c_void_p(state.ctypes.data))

    def run_c():
        bench(T, Y.ctypes.data, U.ctypes.data, state.ctypes.data, o.ctypes.data)

    t_c = best_of(run_c, reps)[0] / T
    n_py = 2000

    def run_py():
        bank.reset()
        for k in range(n_py):
            bank.correct(Y[k])
            bank.predict(U[k])

    t_py = best_of(run_py, max(3, reps // 2))[0] / n_py
    out["c_step_ns"] = t_c * 1e9
    out["c_step_vs_python_step"] = t_py / t_c
    out["c_state_bytes"] = int(blk.state_dtype.itemsize)
    out["c_text_bytes"] = text_size(obj)
    out["c_compiler"] = " ".join(cc) + " " + subprocess.run(
        [*cc, "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    return t_py


def measure(quick=False):
    """One run of every measurement; returns its keys (see the module docstring)."""
    reps = 3 if quick else 7
    out = {}
    cfg, sc = paper_inputs()
    T = sc.timepts.size

    # --- sftc vs python-control ----------------------------------------------------
    sftc_loop(cfg, sc)  # compile / warm up
    t_sftc, _, res = best_of(lambda: sftc_loop(cfg, sc), reps)
    loop, x0, U = python_control_loop(cfg, sc)
    # the same warm-up and best-of-N as sftc's side: a first call (python-control's
    # interconnect caches, numpy's first calls), then the best of `reps` timed calls
    ct.input_output_response(loop, sc.timepts, U, X0=x0)
    t_pc, _, pc = best_of(lambda: ct.input_output_response(loop, sc.timepts, U, X0=x0),
                          reps)
    dev = max(np.abs(pc.outputs[0] - res.position[0]).max(),
              np.abs(pc.outputs[1] - res.shat[0, 0]).max(),
              np.abs(pc.outputs[2] - res.control[0]).max())
    # python-control steps the observer with the dense F (ct.ss), sftc with the factored
    # Sigma A z - L1 (C z); F's eigenvalue 1 integrates the difference of their rounding
    # (about 625 eps per step, |L1| ~ 625) over 15 000 steps: a few 1e-8 at most.
    assert dev < 1e-6, f"python-control and sftc disagree by {dev}"
    out["closed_loop_vs_python_control"] = t_pc / t_sftc
    out["closed_loop_python_control_s"] = t_pc
    out["closed_loop_sftc_s"] = t_sftc
    out["closed_loop_agreement"] = float(dev)

    # --- sftc vs hand-written numba --------------------------------------------------
    run = numba_reference_loop()
    obs, plant = cfg.observer, cfg.plant
    R, S, D = sc.reference(), sc.fault(), sc.disturbance_signal()
    pos, shat = np.empty(T), np.empty(T)
    z0 = np.r_[plant.initial, 0.0] - obs.H[:, 0] * plant.initial[0]
    argsn = (plant.A, plant.B, plant.Dd, obs.SA, obs.L1, obs.descriptor.C, obs.H, obs.L,
             obs.SB, 0.05, PAPER_GAINS["Kp"], PAPER_GAINS["Ki"], PAPER_GAINS["Kd"], 1e-3,
             R, S, D, plant.initial.astype(float), z0, pos, shat)
    run(*argsn)
    assert np.abs(pos - res.position[0]).max() < 1e-9
    # like for like: sftc recording what the hand-written loop records; the two timed
    # alternately, so that a change of the machine's load falls on both
    t_nb = t_sftc2 = float("inf")
    for _ in range(5 * reps):  # sub-millisecond calls: many alternations for a stable min
        t_nb = min(t_nb, best_of(lambda: run(*argsn), 1)[0])
        t_sftc2 = min(t_sftc2, best_of(lambda: sftc_loop(cfg, sc, record=("position", "shat")),
                                       1)[0])
    out["closed_loop_vs_numba_reference"] = t_sftc2 / t_nb
    out["closed_loop_sftc_recording_two_signals_s"] = t_sftc2
    out["closed_loop_numba_reference_s"] = t_nb

    # --- campaign ----------------------------------------------------------------
    Ncamp = 200 if quick else 1000
    for N in (1, 10, 100, 16, Ncamp):
        loop_inputs(sc, N)  # drawn before timing
    sftc_loop(cfg, sc, N=16, record=CAMPAIGN_RECORD)  # compile the parallel kernel
    sftc_loop(cfg, sc, N=16)
    t_camp, _, _ = best_of(lambda: sftc_loop(cfg, sc, N=Ncamp, record=CAMPAIGN_RECORD),
                           1 if quick else 2)
    t_full, _, _ = best_of(lambda: sftc_loop(cfg, sc, N=Ncamp), 1)
    out["campaign_ns_per_run_step_all_signals"] = t_full / (Ncamp * T) * 1e9
    out["campaign_runs"] = Ncamp
    out["campaign_s"] = t_camp
    out["campaign_ns_per_run_step"] = t_camp / (Ncamp * T) * 1e9
    growth = {}
    for N in (1, 10, 100):
        t, _, _ = best_of(lambda: sftc_loop(cfg, sc, N=N, record=CAMPAIGN_RECORD), 2)
        growth[N] = t / (N * T) * 1e9
    growth[Ncamp] = out["campaign_ns_per_run_step"]
    out["ns_per_run_step_by_runs"] = growth

    # --- state dimension -----------------------------------------------------------
    dims = {}
    rng = np.random.default_rng(0)
    for n in (3, 6, 12, 24):
        A = rng.standard_normal((n, n)); A *= 0.95 / np.max(np.abs(np.linalg.eigvals(A)))
        C = rng.standard_normal((1, n)); C = np.vstack([C, C])
        sysn = ct.ss(A, 0.01 * rng.standard_normal((n, 1)), C, 0, dt=1e-3)
        obsn = sftc.design_uio(sysn, Fs=[[1.0], [0.0]], region=sftc.Disk(0.0, 0.9))
        pl = LinearPlant(sysn)
        kw = dict(timepts=sc.timepts, reference=0.0, fault=S, Fs=[[1.0], [0.0]],
                  disturbance=None, initial_state=np.zeros(n), threshold=THRESHOLD)
        simulate_closed_loop(pl, obsn, PAPER_GAINS, **kw)
        t, _, _ = best_of(lambda: simulate_closed_loop(pl, obsn, PAPER_GAINS, **kw), 2)
        dims[n] = t / T * 1e9
    out["ns_per_step_by_state_dimension"] = dims

    # --- observer vs filterpy EKF ----------------------------------------------------
    from filterpy.kalman import ExtendedKalmanFilter

    two = ct.ss(cfg.plant.A, cfg.plant.B, np.vstack([cfg.plant.C, cfg.plant.C]), 0, dt=1e-3)
    obs2 = sftc.design_uio(two, Fs=[[1.0], [0.0]], region=sftc.Disk(0.5, 0.45))
    Y = np.vstack([res.measured[0, 0], res.position[0]])
    Uc = res.control[0][None]
    obs2.estimate(Y[:, :10], Uc[:, :10])
    t_uio, _, _ = best_of(lambda: obs2.estimate(Y, Uc), reps)
    Fa = np.block([[cfg.plant.A, np.zeros((3, 1))], [np.zeros((1, 3)), np.eye(1)]])
    Ba = np.vstack([cfg.plant.B, [[0.0]]])
    Ha = np.array([[1.0, 0, 0, 1.0], [1.0, 0, 0, 0]])
    ekf = ExtendedKalmanFilter(dim_x=4, dim_z=2, dim_u=1)
    ekf.F, ekf.B, ekf.Q, ekf.R = Fa, Ba, np.eye(4) * 1e-6, np.eye(2) * 1e-4
    ekf.x = np.zeros((4, 1))
    Tek = 3000
    hj, hx = (lambda x: Ha), (lambda x: Ha @ x)
    t0 = time.perf_counter()
    for k in range(Tek):
        ekf.update(Y[:, k:k + 1], HJacobian=hj, Hx=hx)
        ekf.predict(u=Uc[:, k:k + 1])
    t_ekf = (time.perf_counter() - t0) / Tek
    out["observer_us_per_step"] = t_uio / T * 1e6
    out["filterpy_ekf_us_per_step"] = t_ekf * 1e6
    out["observer_step_vs_filterpy_ekf"] = t_ekf / (t_uio / T)

    # --- one call of obs.step vs one filterpy predict+update (a real-time loop) -------
    Tc = 3000
    ys = [np.ascontiguousarray(Y[:, k]) for k in range(Tc)]
    us = [np.ascontiguousarray(Uc[:, k]) for k in range(Tc)]
    obs2.reset()
    ref = obs2.estimate(Y[:, :Tc], Uc[:, :Tc], backend="numpy").outputs[:4]
    got = np.array([obs2.step(ys[k], us[k]) for k in range(Tc)]).T
    assert np.abs(got - ref).max() < 1e-9, "step and estimate disagree"

    def per_call_step():
        obs2.reset()
        step = obs2.step
        for k in range(Tc):
            step(ys[k], us[k])

    t_call, _, _ = best_of(per_call_step, reps)
    out["observer_step_us_per_call"] = t_call / Tc * 1e6
    out["observer_step_vs_filterpy_ekf_per_call"] = t_ekf / (t_call / Tc)

    # --- batched Kalman filters vs filterpy ----------------------------------------
    kalman_batch_section(out, reps)

    # --- design ----------------------------------------------------------------------
    d = design_bench.main(["--repeats", "5" if quick else "11"])
    for key in ("design_vs_bare_cvxpy_refined", "design_vs_bare_cvxpy_one_solve",
                "design_vs_bare_cvxpy", "design_uio_s", "bare_cvxpy_refined_s",
                "design_first_solve_s", "bare_cvxpy_s", "bare_refine_solves"):
        out[key] = d[key]
    out["design_sweep_s_per_point"] = d["sweep_s_per_point"]

    t_py_step = c_block_section(out, reps)

    print("\n| quantity | value | goal |\n|---|---|---|")
    print(f"| closed_loop_vs_python_control | {out['closed_loop_vs_python_control']:.0f} "
          f"({t_pc:.2f} s vs {t_sftc * 1e3:.2f} ms, agree to {dev:.1e}) | >= 1000 |")
    print(f"| closed_loop_vs_numba_reference | {out['closed_loop_vs_numba_reference']:.2f} "
          f"({t_sftc2 * 1e3:.2f} ms vs {t_nb * 1e3:.2f} ms, both recording position and "
          f"shat; all signals: {t_sftc * 1e3:.2f} ms) | <= 1.3 |")
    print(f"| campaign_ns_per_run_step ({Ncamp} runs x {T} steps) | "
          f"{out['campaign_ns_per_run_step']:.0f} ({t_camp:.2f} s; recording every signal "
          f"{out['campaign_ns_per_run_step_all_signals']:.0f}) | <= 100 |")
    print(f"| observer_step_vs_filterpy_ekf | {out['observer_step_vs_filterpy_ekf']:.0f} "
          f"({out['observer_us_per_step']:.3f} us vs {out['filterpy_ekf_us_per_step']:.1f} us"
          f" per step) | >= 100 |")
    print(f"| observer_step_vs_filterpy_ekf_per_call | "
          f"{out['observer_step_vs_filterpy_ekf_per_call']:.1f} "
          f"({out['observer_step_us_per_call']:.2f} us per obs.step call vs "
          f"{out['filterpy_ekf_us_per_step']:.1f} us) | >= 8 |")
    for key, goal in (("kalman_batch_vs_filterpy", "| >= 20 |"),
                      ("kalman_ukf_batch_vs_filterpy", "| |")):
        name = key.replace("_vs_filterpy", "")
        print(f"| {key} (100 runs) | {out[key]:.0f} ({out[name + '_filterpy_us_per_run_step']:.1f}"
              f" us vs {out[name + '_us_per_run_step']:.2f} us per run-step, agree to "
              f"{out[name + '_agreement']:.1e}) {goal}")
    print(f"| design_vs_bare_cvxpy_refined | {out['design_vs_bare_cvxpy_refined']:.2f} "
          f"({out['design_uio_s'] * 1e3:.1f} ms vs {out['bare_cvxpy_refined_s'] * 1e3:.1f} "
          f"ms, both to a 1 % gamma bracket) | <= 1.5 |")
    print(f"| design_vs_bare_cvxpy_one_solve | {out['design_vs_bare_cvxpy_one_solve']:.2f} "
          f"({out['design_first_solve_s'] * 1e3:.1f} ms vs {out['bare_cvxpy_s'] * 1e3:.1f} "
          f"ms; sweep: {out['design_sweep_s_per_point'] * 1e3:.1f} ms per point) | <= 1.2 |")
    if t_py_step is not None:
        print(f"| c_step_ns (triplex bank, chi2, -O2) | {out['c_step_ns']:.0f} (Python "
              f"correct + predict {t_py_step * 1e6:.1f} us) | <= 300 |")
        print(f"| c_step_vs_python_step | {out['c_step_vs_python_step']:.0f} (state "
              f"{out['c_state_bytes']} B, .text {out['c_text_bytes']} B; "
              f"{out['c_compiler']}) | >= 20 |")
    print("| ns per run-step by runs | " + ", ".join(f"N={k}: {v:.0f}" for k, v in growth.items()) + " | |")
    print("| ns per step by state dimension n | " + ", ".join(f"n={k}: {v:.0f}" for k, v in dims.items()) + " | |")
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", metavar="FILE", help="also write the last run's keys here")
    ap.add_argument("--quick", action="store_true", help="fewer repeats, 200-run campaign")
    ap.add_argument("--runs", type=int, default=3,
                    help="independent runs of every measurement (default 3; the results "
                         "file keeps each run, the README gives their range)")
    _results.add_argument(ap, "speed")
    args = ap.parse_args(argv)
    if args.runs < 1:
        ap.error(f"--runs must be a positive integer; found {args.runs}")
    runs = []
    for i in range(args.runs):
        print(f"\n## run {i + 1} of {args.runs}", flush=True)
        runs.append(measure(args.quick))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(dict(runs[-1], machine=_results.machine()), fh, indent=2)
    _results.write(_results.path(args, argv, "speed"), {"quick": args.quick, "runs": runs})
    return runs[-1]


if __name__ == "__main__":
    main()
