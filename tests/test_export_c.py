"""sftc.export_c: the generated C computes what the certified Python object computes.

Proof of equivalence (issue 25): the generated code is compiled with the system C
compiler (``CC``, default ``cc``) at ``-std=c99 -Wall -Wextra -Wpedantic -Werror -O2``
into a shared object, called by ctypes on closed-loop records of 10^5 samples made by the
Python objects, and compared with them:

- double precision: every signal within 1e-12 of the Python one, normalised by the
  signal's largest magnitude over the record (``max_k |c_k - p_k| / max_k |p_k|``; a
  per-sample relative error is meaningless where a signal crosses zero). Both sides
  evaluate the same operations in the same order; what is left is the order of numpy's
  BLAS products against C's index-order sums, a few units of 1e-16 per step times the
  gains' cancellation (``L1 (C z)``), which the stable F of a certified observer does not
  accumulate. The flexible-joint observer's |L1| of 6e4 makes that floor about 2e-13
  (measured: Python's own numba and numpy paths differ by 1.9e-13 on this record, the C
  by as much from either); the MMP bank's about 1e-14. 1e-12 fails for a wrong matrix,
  order or index.
- alarms and isolation decisions identical at every sample.
- single precision: the deviation is measured and must stay below the first-order
  rounding bound derived in :func:`_float_bound`.

Without a compiler these tests skip with the reason, except when the environment sets
``CI`` (then they fail).
"""

import copy
import os

import numpy as np
import pytest

import sftc
from sftc.export.build import CBlock, compile_block, find_compiler, heap_symbols
from sftc.residual_tests import Detector

T = 100_000
U_FLOAT = 2.0 ** -24  # unit roundoff of IEEE single


def _need_cc():
    if find_compiler() is None:
        msg = f"no C compiler ({os.environ.get('CC', 'cc')} not found; set CC)"
        if os.environ.get("CI"):
            pytest.fail(msg + ": CI is set, so the proof of equivalence must run")
        pytest.skip(msg)


def _build(obj, tmp_path, name, precision="double"):
    _need_cc()
    exp = sftc.export_c(obj, tmp_path, name=name, precision=precision)
    obj_file, so = compile_block(exp)
    assert heap_symbols(obj_file) == []  # nm: no malloc/calloc/realloc/free
    return exp, CBlock(exp, so)


def _dev(c, p):
    """max |c - p| / max |p| over the record (the normalisation of the module)."""
    c, p = np.asarray(c, float), np.asarray(p, float)
    return float(np.max(np.abs(c - p)) / np.max(np.abs(p)))


# ------------------------------------------------------------------ the records
@pytest.fixture(scope="module")
def flexible():
    """The flexible-joint arm of Raghavan and Hedrick (linearised about theta_l = 0), a
    UIO for a fault on its speed sensor, and a closed loop of 10^5 samples (compiled
    loop): PID on the motor angle, a square reference, noise, a bias and a ramp fault."""
    import control as ct

    from sftc.plants.flexible_joint import (FLEXIBLE_JOINT_A, FLEXIBLE_JOINT_B,
                                            GRAVITY_GAIN)

    A = FLEXIBLE_JOINT_A.copy()
    A[3, 2] -= GRAVITY_GAIN  # d/dtheta of -3.33 sin(theta) at 0
    sys = ct.c2d(ct.ss(A, FLEXIBLE_JOINT_B, np.eye(4)[:2], 0), 1e-3)
    obs = sftc.design_uio(sys, Fs=[[0.0], [1.0]], region=sftc.Disk(0.5, 0.45))
    t = np.arange(T) * 1e-3
    ref = 0.5 * np.sign(np.sin(2 * np.pi * t / 8.0))
    fault = np.where((t > 20) & (t < 50), 0.2, 0.0) + np.where(t > 70, 0.01 * (t - 70), 0)
    noise = 1e-3 * np.random.default_rng(0).standard_normal((1, 2, T))
    sig = sftc.simulate_closed_loop(sys, obs, dict(Kp=2.0, Ki=0.5, Kd=0.05), timepts=t,
                                    reference=ref, fault=fault, Fs=[[0.0], [1.0]],
                                    noise=noise, threshold=0.05, sftc=True)
    assert np.isfinite(sig.measured).all() and sig.alarm[0].any()
    return obs, sig.measured[0], sig.control[0][None], sig


@pytest.fixture(scope="module")
def triplex():
    """The MMP triplex bank (sftc.casestudy.triplex) and a closed loop of 10^5 samples on
    its reduced model: PID on sensor 0, sensor noise 2 um, faults on sensors 1 then 2."""
    from sftc.casestudy.triplex import NOISE_STD, triplex_model
    from sftc.pid import PAPER_GAINS

    sys, Dd = triplex_model()
    bank = sftc.design_uio_bank(sys, Dd=Dd, region=sftc.Disk(0.5, 0.45))
    obs = sftc.design_uio(sys, Fs=np.eye(3)[:, [0]], Dd=Dd, region=sftc.Disk(0.5, 0.45))
    t = np.arange(T) * 1e-3
    ref = 1.5 + np.sign(np.sin(2 * np.pi * t / 10.0))
    s = np.zeros((3, T))
    s[1, (t > 4) & (t < 40)] = 0.3
    s[2, t > 60] = 0.02 * np.sin(t[t > 60])  # small: in and out of the thresholds
    noise = NOISE_STD * np.random.default_rng(1).standard_normal((1, 3, T))
    sig = sftc.simulate_closed_loop(sys, obs, PAPER_GAINS, timepts=t, reference=ref,
                                    fault=s, Fs=np.eye(3), noise=noise, threshold=1.0)
    return bank, sig.measured[0], sig.control[0][None], NOISE_STD ** 2


# ------------------------------------------------------------------ the observer
def test_observer_double_equals_estimate(flexible, tmp_path):
    obs, Y, U, sig = flexible
    exp, blk = _build(obs, tmp_path, "fj_uio")
    out, rc = blk.run(Y, U)
    assert not rc.any()
    res = obs.estimate(Y, U)
    n, q = obs.nplant, obs.nfaults
    xhat, shat = res.outputs[:n], res.outputs[n:n + q]
    print(f"observer, double: xhat {_dev(out['xhat'].T, xhat):.2g}, shat "
          f"{_dev(out['shat'].T, shat):.2g}, r {_dev(out['r'].T, Y - obs.plant_C @ xhat):.2g}")
    assert _dev(out["xhat"].T, xhat) < 1e-12
    assert _dev(out["shat"].T, shat) < 1e-12
    assert _dev(out["r"].T, Y - obs.plant_C @ xhat) < 1e-12
    # and the loop's own (compiled, numba) observer, an independent evaluation; it
    # starts at the true state x_0 = 0 and zero fault (observer_initial="exact")
    blk = CBlock(exp, compile_block(exp)[1])
    blk.set_z(obs.batch_start(1, np.zeros((1, obs.nstates)), Y[None, :, 0])[0])
    out, rc = blk.run(Y, U)
    assert _dev(out["xhat"].T, sig.xhat[0]) < 1e-12
    assert _dev(out["shat"].T, sig.shat[0]) < 1e-12


def test_observer_split_equals_python(flexible, tmp_path):
    """NAME_correct / NAME_predict against the object's correct / predict."""
    obs, Y, U, _ = flexible
    exp, blk = _build(obs, tmp_path, "fj_split")
    with pytest.raises(ValueError, match="returned 3"):  # NAME_ESEQ: predict first
        blk.predict(U[:, 0])
    py = copy.deepcopy(obs)
    py.reset()
    got, want = [], []
    for k in range(3000):
        est = py.correct(Y[:, k])
        c = blk.correct(Y[:, k])
        got.append(np.concatenate([c["xhat"], c["shat"], c["r"]]))
        want.append(np.concatenate([est.xhat, est.shat, est.r]))
        py.predict(U[:, k])
        blk.predict(U[:, k])
    got, want = np.array(got), np.array(want)
    for j in range(got.shape[1]):  # each signal by its own largest magnitude
        assert _dev(got[:, j], want[:, j]) < 1e-12


def test_observer_nan_policy(flexible, tmp_path):
    obs, Y, U, _ = flexible
    Y = Y[:, :20_000].copy()
    U = U[:, :20_000]
    Y[1, [5, 6, 900]] = np.nan
    Y[0, 12_345] = np.inf
    hold = copy.deepcopy(obs)
    hold.nan_policy = "hold"
    _, blk = _build(hold, tmp_path, "fj_hold")
    out, rc = blk.run(Y, U)
    assert not rc.any()
    held = ~np.isfinite(Y)
    assert np.array_equal(out["held"].T.astype(bool), held)
    ref = obs.estimate(Y, U, nan_policy="hold")
    assert _dev(out["xhat"].T, ref.outputs[:obs.nplant]) < 1e-12
    # nan_policy="raise": the sample is refused (NAME_EBADY) and nothing changes, as
    # Python's ValueError leaves the observer as it was
    _, blk = _build(obs, tmp_path / "raise", "fj_raise")
    out, rc = blk.run(Y, U)
    bad = held.any(axis=0)
    assert np.array_equal(rc != 0, bad) and set(rc[bad]) == {1}
    ref = obs.estimate(Y[:, ~bad], U[:, ~bad])
    assert _dev(out["xhat"][~bad].T, ref.outputs[:obs.nplant]) < 1e-12


def _gamma(k):
    return k * U_FLOAT / (1 - k * U_FLOAT)


def _float_bound(member, Z, Y, U):
    """First-order bound on the single-precision deviation of ``xbar = z + H y`` and of
    ``r = y - C_bar xbar``, componentwise (Higham's model, |fl(a op b) - a op b| <= u |a
    op b|).

    One step ``z+ = ((SA z - L1 (C z)) + SB u) + L y`` with constants and inputs rounded
    to float differs from the exact one by ``delta_k``, componentwise at most
    ``gamma_K (|SA||z| + |L1|(|C||z|) + |SB||u| + |L||y|)``, where ``K = nz + 2 p + m +
    6`` counts the rounding of a constant and of an input (2), the inner products (the
    nested ``L1 (C z)`` the longest, nz + p terms), and the three outer additions, p + m
    to spare. The deviation obeys ``e+ = F e + delta``, so ``|e_k| <= M max_k delta_k``
    componentwise with ``M = sum_j |F^j|``. Then ``xbar`` adds ``gamma_(p+3) (|z| +
    |H||y|)`` and ``r`` adds ``|C| |d xbar| + gamma_(nz+3) (|y| + |C||xbar|)``. The
    double reference differs from exact arithmetic by 1e-16 relative, 1e-9 of this bound:
    neglected. A worst case: every rounding at its largest and of one sign.
    """
    A = np.abs
    F, SA, L1, C, SB, L, H = (member.F, member.SA, member.L1, member.descriptor.C,
                              member.SB, member.L, member.H)
    nz, p, m = F.shape[0], C.shape[0], SB.shape[1]
    M, Fj = np.zeros((nz, nz)), np.eye(nz)
    for _ in range(20_000):
        M += A(Fj)
        if np.max(A(Fj)) < 1e-18 * np.max(M):
            break
        Fj = Fj @ F
    else:
        raise AssertionError("sum of |F^j| did not converge")
    K = nz + 2 * p + m + 6
    delta = _gamma(K) * (A(SA) @ A(Z) + A(L1) @ (A(C) @ A(Z)) + A(SB) @ A(U) + A(L) @ A(Y))
    e = M @ np.max(delta, axis=1)
    dx = e[:, None] + _gamma(p + 3) * (A(Z) + A(H) @ A(Y))  # (nz, T)
    Xb = Z + H @ Y
    dr = A(C) @ dx + _gamma(nz + 3) * (A(Y) + A(C) @ A(Xb))
    return dx, dr


def test_observer_single_precision_bounded(flexible, tmp_path):
    obs, Y, U, _ = flexible
    _, blk = _build(obs, tmp_path, "fj_float", precision="single")
    assert blk.out.dtype["xhat"].base == np.float32
    out, rc = blk.run(Y, U)
    assert not rc.any()
    res = obs.estimate(Y, U)
    n = obs.nplant
    Xb = res.outputs[:obs.nstates]
    dev_x = np.abs(np.vstack([out["xhat"].T, out["shat"].T]) - Xb)
    dev_r = np.abs(out["r"].T - (Y - obs.plant_C @ Xb[:n]))
    dx, dr = _float_bound(obs, res.states, Y, U)
    # r here is the fault residual y - C xhat: C_bar's plant columns
    dr = np.abs(obs.plant_C) @ dx[:n] + _gamma(n + 3) * (np.abs(Y) + np.abs(obs.plant_C)
                                                         @ np.abs(Xb[:n]))
    print(f"single precision: max |dxbar| {dev_x.max():.3g} (max of its bound "
          f"{dx.max():.3g}), max |dr| {dev_r.max():.3g} (bound {dr.max():.3g}); "
          f"max |xbar| {np.max(np.abs(Xb)):.3g}")
    assert np.all(dev_x <= dx) and np.all(dev_r <= dr)
    measured_x = dev_x.max()
    # really float: far above double rounding
    assert measured_x > 1e3 * np.finfo(float).eps * np.max(np.abs(Xb))


# ------------------------------------------------------------------ the bank
TESTS = [("chi2", {}), ("cusum", {"threshold": "approx"}),
         ("residual-glr", {"threshold": "approx", "window": 20}), ("glr", {"window": 50}),
         ("fixed", {"threshold": 0.05})]


def _glr_step_form(det, R):
    """The GLR of Detector.step over a record R (h, p, T), vectorised over time: the
    sums of the last n = 1..M whitened residuals accumulated newest first, as the
    stepping form does (isolate's record form differences a running cumulative sum,
    whose rounding grows with the record: it is not the oracle for 1e-12)."""
    h, p, T = R.shape
    M = det.options["window"]
    G = np.zeros((h, T))
    for i in range(h):
        rho = det.W[i] @ R[i]  # (d, T)
        acc = np.zeros_like(rho)
        for n in range(1, M + 1):
            acc[:, n - 1:] = acc[:, n - 1:] + rho[:, :T - n + 1]
            val = np.sum(acc ** 2, axis=0) / n
            G[i] = np.maximum(G[i], val)
    return G


@pytest.mark.parametrize("test,options", TESTS, ids=[t for t, _ in TESTS])
def test_bank_double_equals_isolate(triplex, tmp_path, test, options):
    bank, Y, U, R = triplex
    bank = copy.deepcopy(bank).configure(noise_cov=R, false_alarm=1e-3, test=test,
                                         **options)
    _, blk = _build(bank, tmp_path, f"mmp_{test.replace('-', '_')}")
    out, rc = blk.run(Y, U)
    assert not rc.any()
    res = bank.isolate(Y, U, noise_cov=R, false_alarm=1e-3, test=test, **options)
    assert res.alarm.any() and (res.isolated >= 0).any()
    assert np.array_equal(out["alarm"].astype(bool), res.alarm)
    assert np.array_equal(out["isolated"], res.isolated)
    h, p = bank.nmembers, bank.noutputs
    rm = out["rm"].reshape(T, h, p).transpose(1, 2, 0)
    assert _dev(rm, res.residuals) < 1e-12
    G = (_glr_step_form(bank.detector_, res.residuals) if test == "residual-glr"
         else res.statistics)
    assert _dev(out["g"].T, G) < 1e-12
    # the margin of the decisions: how close any score came to its threshold
    score = G / bank.detector_.thresholds[:, None]
    iso_n = np.sum(res.isolated >= 0)
    print(f"{test}: {int(res.alarm.sum())} alarm samples, {int(iso_n)} isolated; min "
          f"|score - 1| {np.min(np.abs(score - 1)):.3g}; r {_dev(rm, res.residuals):.2g}, "
          f"g {_dev(out['g'].T, G):.2g}")
    iso = res.isolated >= 0
    est = res.fault_estimate
    assert _dev(out["shat"][iso].T, est[:, iso]) < 1e-12
    assert np.all(out["shat"][~iso] == 0)


def test_bank_split_equals_correct_predict(triplex, tmp_path):
    """NAME_correct / NAME_predict against bank.correct / predict (xhat, shat, r, g)."""
    bank, Y, U, R = triplex
    bank = copy.deepcopy(bank).configure(noise_cov=R, false_alarm=1e-3, test="chi2")
    _, blk = _build(bank, tmp_path, "mmp_split")
    bank.reset()
    got, want, isolated = [], [], 0
    for k in range(6000):  # past the onset of the fault on sensor 1 (4 s)
        est = bank.correct(Y[:, k])
        c = blk.correct(Y[:, k])
        assert c["alarm"] == est.alarm and c["isolated"] == est.isolated
        isolated += est.isolated >= 0
        got.append(np.concatenate([c["xhat"], c["shat"], c["rm"], c["g"]]))
        want.append(np.concatenate([est.xhat, est.shat, est.r.ravel(), est.g]))
        bank.predict(U[:, k])
        blk.predict(U[:, k])
    assert isolated > 0
    got, want = np.array(got), np.array(want)
    # each vector by its largest magnitude (a member's residual on the sensor it is
    # decoupled from is rounding noise about 0: its own scale would be meaningless)
    n, p, h = bank.nplant, bank.noutputs, bank.nmembers
    for a, b in ((0, n), (n, n + p), (n + p, n + p + h * p), (n + p + h * p, None)):
        assert _dev(got[:, a:b], want[:, a:b]) < 1e-12


def test_bank_single_precision_bounded(triplex, tmp_path):
    bank, Y, U, R = triplex
    bank = copy.deepcopy(bank).configure(noise_cov=R, false_alarm=1e-3, test="chi2")
    _, blk = _build(bank, tmp_path, "mmp_float", precision="single")
    out, rc = blk.run(Y, U)
    assert not rc.any()
    res = bank.isolate(Y, U, noise_cov=R, false_alarm=1e-3, test="chi2")
    h, p = bank.nmembers, bank.noutputs
    rm = out["rm"].reshape(T, h, p).transpose(1, 2, 0)
    for i, mem in enumerate(bank.members):
        Z = mem.estimate(Y, U).states
        _, dr = _float_bound(mem, Z, Y, U)
        dev = np.abs(rm[i] - res.residuals[i])
        print(f"member {i}: single precision max |dr| {dev.max():.3g} (max of its bound "
              f"{dr.max():.3g})")
        assert np.all(dev <= dr)
    differ = int(np.sum(out["alarm"].astype(bool) != res.alarm))
    print(f"single precision: alarms differ at {differ} of {T} samples")


def test_constants_round_trip_and_header(flexible, tmp_path):
    """Every constant printed with 17 digits reads back as the same double; the header
    carries the certificate's summary, the version and the interface."""
    import re

    obs, *_ = flexible
    exp = sftc.export_c(obs, tmp_path, name="fj")
    src, hdr = open(exp.source).read(), open(exp.header).read()
    for key, M in (("H", obs.H), ("SA", obs.SA), ("L1", obs.L1), ("L", obs.L),
                   ("SB", obs.SB), ("C", obs.descriptor.C)):
        body = re.search(rf"fj_real fj_{key}\[\d+\] = {{(.*?)}};", src, re.S).group(1)
        assert np.array_equal(np.array([float(v) for v in body.split(",")]), M.ravel())
    cert = obs.certificate
    assert f"region {cert.region}" in hdr and "cond(P)" in hdr and sftc.__version__ in hdr
    for decl in ("#define fj_NY 2", "#define fj_NU 1", "#define fj_NX 4", "#define fj_NF 1",
                 "typedef double fj_real;", "void fj_init(fj_state *s);",
                 "int fj_step(fj_state *s, const fj_real y[fj_NY], const fj_real u[fj_NU], "
                 "fj_output *out);", "int fj_correct(", "int fj_predict("):
        assert decl in hdr
    for field in ("xhat[4]", "shat[1]", "r[2]", "int alarm;", "int isolated;"):
        assert field in hdr
    includes = set(re.findall(r"#include <([^>]+)>", src + hdr))
    assert includes <= {"math.h", "stdint.h", "stddef.h"}


# ------------------------------------------------------------------ other shapes
def test_operating_point_and_feedthrough(tmp_path):
    """An observer and a bank about an operating point (absolute signals in and out),
    and an observer with a feedthrough D from u (NAME_step only: no split)."""
    import control as ct

    op = sftc.OperatingPoint(x=[2.0, -1.0], u=[0.5], y=[2.0, 2.0, 1.0])
    sys = ct.ss([[0.9, 0.1], [0.0, 0.8]], [[0.0], [1.0]],
                [[1.0, 0.0], [1.0, 0.0], [0.0, 1.0]], 0, dt=0.01)
    rng = np.random.default_rng(3)
    Tn = 20_000
    Y = op.y[:, None] + 0.1 * rng.standard_normal((3, Tn))
    Y[0, Tn // 2:] += 0.5
    U = op.u[:, None] + rng.standard_normal((1, Tn))
    obs = sftc.design_uio(sys, Fs=[[1.0], [0.0], [0.0]], region=sftc.Disk(0.0, 0.6),
                          operating_point=op)
    exp, blk = _build(obs, tmp_path, "op_uio")
    out, rc = blk.run(Y, U)
    res = obs.estimate(Y, U)
    assert not rc.any() and exp.split
    assert _dev(out["xhat"].T, res.outputs[:2]) < 1e-12
    assert _dev(out["shat"].T, res.outputs[2:3]) < 1e-12
    bank = sftc.design_uio_bank(sys, region=sftc.Disk(0.0, 0.6), operating_point=op)
    bank.configure(noise_cov=0.01, false_alarm=1e-3, test="chi2")
    _, blk = _build(bank, tmp_path / "bank", "op_bank")
    out, rc = blk.run(Y, U)
    ref = bank.isolate(Y, U, noise_cov=0.01, false_alarm=1e-3)  # absolute signals
    assert not rc.any() and (ref.isolated == 0).any()
    assert np.array_equal(out["isolated"], ref.isolated)
    assert np.array_equal(out["alarm"].astype(bool), ref.alarm)
    iso = ref.isolated >= 0
    assert _dev(out["shat"][iso].T, ref.fault_estimate[:, iso]) < 1e-12
    bank.reset()
    blk = CBlock(blk.export, compile_block(blk.export)[1])  # a fresh start, z = 0
    for k in range(400):
        want = bank.correct(Y[:, k]).xhat
        bank.predict(U[:, k])
        got = blk.correct(Y[:, k])["xhat"]
        blk.predict(U[:, k])
        assert _dev(got, want) < 1e-12  # absolute: x_op added back
    fed = sftc.design_uio(ct.ss(sys.A, sys.B, sys.C, [[0.0], [0.3], [0.1]], dt=0.01),
                          Fs=[[1.0], [0.0], [0.0]], region=sftc.Disk(0.0, 0.6))
    exp, blk = _build(fed, tmp_path / "fed", "fed_uio")
    assert not exp.split and "fed_uio_correct" not in open(exp.header).read()
    out, rc = blk.run(Y, U)
    res = fed.estimate(Y, U)
    assert not rc.any()
    assert _dev(out["xhat"].T, res.outputs[:2]) < 1e-12
    assert _dev(out["shat"].T, res.outputs[2:3]) < 1e-12
    D = np.asarray(fed.descriptor.D)
    assert _dev(out["r"].T, Y - fed.plant_C @ res.outputs[:2] - D @ U) < 1e-12
    before = blk.states.copy()
    _, rc = blk.run(Y[:, :1], np.full((1, 1), np.nan))
    # EBADU, and the state unchanged, field by field, bitwise (not the raw bytes: the
    # struct's padding is undefined, and numpy < 2 copies a structured array by field)
    assert rc[0] == 2
    assert all(blk.states[f].tobytes() == before[f].tobytes() for f in before.dtype.names)


def test_missing_compiler_skips_or_fails_under_ci(monkeypatch):
    monkeypatch.setenv("CC", "/nonexistent/cc")
    monkeypatch.delenv("CI", raising=False)
    with pytest.raises(pytest.skip.Exception, match="no C compiler"):
        _need_cc()
    monkeypatch.setenv("CI", "1")
    with pytest.raises(pytest.fail.Exception, match="CI is set"):
        _need_cc()


# ------------------------------------------------------------------ in the loop
def test_loop_block_in_closed_loop(triplex, tmp_path):
    """The compiled bank as the loop's bank (LoopBlock, sftc reproduce's rerun) against
    the Python bank in the same loop: same positions to rounding, same decisions."""
    from sftc.casestudy.triplex import triplex_model
    from sftc.export.build import LoopBlock
    from sftc.pid import PAPER_GAINS

    bank, _, _, R = triplex
    bank = copy.deepcopy(bank).configure(noise_cov=R, false_alarm=1e-3, test="cusum",
                                         threshold="approx")
    exp, _ = _build(bank, tmp_path, "mmp_loop")
    sys, _ = triplex_model()
    t = np.arange(3000) * 1e-3
    noise = 2e-3 * np.random.default_rng(2).standard_normal((2, 3, t.size))
    kw = dict(timepts=t, reference=1.5 + 0.5 * (t > 0.5), fault=0.3 * (t > 1.0),
              Fs=np.eye(3)[:, [0]], noise=noise, threshold=0.0, sftc=[False, True],
              initial_state=[1.0, 0.0, 0.0])
    py = sftc.simulate_closed_loop(sys, bank, PAPER_GAINS, **kw)
    c = sftc.simulate_closed_loop(sys, LoopBlock(bank, exp, compile_block(exp)[1]),
                                  PAPER_GAINS, **kw)
    assert np.array_equal(c.shat != 0, py.shat != 0) and (py.shat[1] != 0).any()
    assert _dev(c.position, py.position) < 1e-12
    assert _dev(c.xhat, py.xhat) < 1e-12


def test_reproduce_without_compiler(monkeypatch):
    """sftc reproduce: without a C compiler one line, and null in the JSON."""
    from sftc.casestudy.reproduce import c_block_check

    monkeypatch.setenv("CC", "/nonexistent/cc")
    res = {"triplex": {"cases": [{"run": 1}, {"run": 3}]}}
    line = c_block_check(res)
    assert line.startswith("C block: no C compiler") and "\n" not in line
    assert all(c["c_block_max_deviation"] is None for c in res["triplex"]["cases"])


# ------------------------------------------------------------------ the controller side
def _replay(ctrl, sig, R, tmp_path, name, xbar0, y_op=0.0):
    """The exported controller fed the simulator's measurements: its controls, switch
    and compensated measurements against the simulator's record (run 0)."""
    from sftc.export.build import initial_z

    exp, blk = _build(ctrl, tmp_path, name)
    Y = sig.measured[0]
    blk.set_z(initial_z(ctrl.estimator, 1, xbar0, (Y[:, 0] - y_op)[None])[0])
    out, rc = blk.control(R, Y)
    assert not rc.any()
    u = sig.control[0].reshape(-1, Y.shape[1])
    print(f"{name}: u {_dev(out['u'].T, u):.2g}, yc {_dev(out['yc'].T, sig.compensated[0]):.2g}, "
          f"{int(out['compensating'].sum())} compensating samples")
    assert _dev(out["u"].T, u) < 1e-12
    assert _dev(out["yc"].T, sig.compensated[0]) < 1e-12
    assert np.array_equal(out["alarm"].astype(bool), sig.alarm[0])
    assert np.array_equal(out["compensating"].astype(bool), sig.compensating[0])
    return out


def test_controller_flexible_joint(flexible, tmp_path):
    """One PID with saturation and clamping anti-windup, the switch with hold."""
    from sftc.export import LoopController

    obs, _, _, _ = flexible
    sys = obs.descriptor  # the same discretised arm, from the observer's model
    import control as ct

    plant = ct.ss(sys.A[:4, :4], sys.B[:4], sys.plant_C, 0, dt=1e-3)
    t = np.arange(30_000) * 1e-3
    ref = 0.5 * np.sign(np.sin(2 * np.pi * t / 8.0))
    fault = np.where(t > 10, 0.2, 0.0)
    noise = 1e-3 * np.random.default_rng(5).standard_normal((1, 2, t.size))
    pid = dict(Kp=2.0, Ki=0.5, Kd=0.05, output_limits=(-0.6, 0.6))
    sig = sftc.simulate_closed_loop(plant, obs, pid, timepts=t, reference=ref, fault=fault,
                                    Fs=[[0.0], [1.0]], noise=noise, threshold=0.05, hold=25,
                                    backend="numpy")
    # saturated at times, and the hold keeps compensating after alarms
    assert (np.abs(sig.control[0]) == 0.6).any()
    assert (sig.compensating[0] & ~sig.alarm[0]).any()
    ctrl = LoopController(obs, pid, threshold=0.05, hold=25)
    _replay(ctrl, sig, ref[None], tmp_path, "fj_ctrl", np.zeros((1, obs.nstates)))


def test_controller_two_loops(tmp_path):
    """Johansson's quadruple tank (tests/test_multiloop.py): two PI loops, back-
    calculation anti-windup on one, derivative on the measurement on the other."""
    from sftc.export import LoopController
    from test_multiloop import quadruple_tank

    P = quadruple_tank()
    Fs = np.array([[1.0], [0.0], [0.0], [0.0]])
    obs = sftc.design_uio(P, Fs=Fs, region=sftc.Disk(0.0, 0.99))
    t = np.arange(3000) * 1.0
    ref = np.vstack([0.5 * (t >= 20), -0.3 * (t >= 100)])
    pids = [dict(Kp=3.0, Ki=0.1, Kd=0.0, output_limits=(-1.0, 1.0),
                 anti_windup="backcalc"),
            dict(Kp=2.7, Ki=2.7 / 40, Kd=0.5, derivative="measurement")]
    noise = 0.01 * np.random.default_rng(6).standard_normal((1, 4, t.size))
    kw = dict(timepts=t, reference=ref, fault=np.where(t >= 200, 0.5, 0.0), Fs=Fs,
              noise=noise, threshold=0.1, feedback=[0, 1], control_inputs=[0, 1])
    sig = sftc.simulate_closed_loop(P, obs, pids, backend="numpy", **kw)
    ctrl = LoopController(obs, pids, threshold=0.1, feedback=[0, 1])
    _replay(ctrl, sig, ref, tmp_path, "tank", np.zeros((1, obs.nstates)))


def test_controller_triplex_bank(triplex, tmp_path):
    """The triplex bank's loop (threshold 0: the bank's test switches), the MMP's
    reduced model, the fault on the sensor fed back."""
    from sftc.casestudy.triplex import triplex_model
    from sftc.export import LoopController
    from sftc.pid import PAPER_GAINS

    bank, _, _, R = triplex
    bank = copy.deepcopy(bank).configure(noise_cov=R, false_alarm=1e-3, test="chi2")
    sys, _ = triplex_model()
    t = np.arange(4000) * 1e-3
    ref = 1.5 + 0.5 * (t > 0.5)
    noise = 2e-3 * np.random.default_rng(7).standard_normal((1, 3, t.size))
    sig = sftc.simulate_closed_loop(sys, bank, PAPER_GAINS, timepts=t, reference=ref,
                                    fault=0.3 * (t > 1.0), Fs=np.eye(3)[:, [1]],
                                    noise=noise, threshold=0.0, feedback=1,
                                    initial_state=[1.0, 0.0, 0.0])
    ctrl = LoopController(bank, PAPER_GAINS, threshold=0.0, feedback=1)
    xbar0 = np.array([[1.0, 0.0, 0.0, 0.0, 0.0, 0.0]])
    out = _replay(ctrl, sig, ref[None], tmp_path, "tpx_ctrl", xbar0)
    assert (out["isolated"] == 1).any()
    assert np.array_equal(out["shat"].T != 0, sig.shat[0] != 0)


# ------------------------------------------------------------------ the command line
def test_cli_export_c(tmp_path, capsys):
    from sftc.cli import main

    assert main(["export-c", "dual-sensor", "--out", str(tmp_path), "--precision",
                 "single"]) == 0
    assert "typedef float dual_sensor_real;" in (tmp_path / "dual_sensor.h").read_text()
    assert main(["export-c", "paper", "--out", str(tmp_path)]) == 2
    assert main(["export-c", "nope", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "paper: obj is not certified" in err and "CONFIG must be one of" in err


# ------------------------------------------------------------------ bad input
def test_bad_input(flexible, triplex, tmp_path):
    obs, *_ = flexible
    bank, *_ = triplex
    uncertified = copy.copy(obs)
    uncertified.certificate = None
    with pytest.raises(ValueError, match="not certified"):
        sftc.export_c(uncertified, tmp_path, name="x")
    unconfigured = copy.copy(bank)
    unconfigured.detector_ = None
    with pytest.raises(sftc.NotFittedError, match="not configured"):
        sftc.export_c(unconfigured, tmp_path, name="x")
    for bad in ("1abc", "a-b", "int", "", "a" * 21, "_x"):
        with pytest.raises(ValueError, match="name must be a C identifier"):
            sftc.export_c(obs, tmp_path, name=bad)
    with pytest.raises(TypeError, match="name must be a str"):
        sftc.export_c(obs, tmp_path, name=3)
    with pytest.raises(ValueError, match="precision must be one of 'double', 'single'; "
                                         "found 'half'"):
        sftc.export_c(obs, tmp_path, name="x", precision="half")
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    with pytest.raises(OSError, match="directory"):
        sftc.export_c(obs, blocker / "sub", name="x")
    with pytest.raises(TypeError, match="UnknownInputObserver or a configured UIOBank"):
        sftc.export_c(object(), tmp_path, name="x")
    from sftc.export import LoopController

    pid = dict(Kp=1.0, Ki=0.0, Kd=0.0)
    with pytest.raises(ValueError, match="not certified"):
        sftc.export_c(LoopController(uncertified, pid, threshold=0.1), tmp_path, name="x")
    with pytest.raises(ValueError, match=r"feedback must give one measurement in 0\.\.1"):
        sftc.export_c(LoopController(obs, pid, threshold=0.1, feedback=2), tmp_path,
                      name="x")
    with pytest.raises(ValueError, match="at most 18 characters for a controller"):
        sftc.export_c(LoopController(obs, pid, threshold=0.1), tmp_path, name="a" * 19)
    with pytest.raises(ValueError, match="threshold must be"):
        sftc.export_c(LoopController(obs, pid, threshold=-1.0), tmp_path, name="x")
    other = copy.copy(bank)
    other.detector_ = Detector("joint", [np.eye(3)] * 3, [1.0] * 3, {})
    with pytest.raises(ValueError, match="export_c supports tests 'chi2', 'cusum', "
                                         "'residual-glr', 'glr', 'fixed'; found 'joint'"):
        sftc.export_c(other, tmp_path, name="x")
