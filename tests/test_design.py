import warnings

import control as ct
import numpy as np
import pytest

import sftc
from sftc.lmi.certificate import certify, lmi_values
from sftc.lmi.theorems import lmi_data
from conftest import (PAPER_A, PAPER_B, PAPER_C, PAPER_DD, PAPER_L1, TS, TWO_SENSOR_FS,
                      simulate_plant)


# ----------------------------------------------------------------------------- paper case
def test_paper_design_refused_with_report(paper_sys):
    with pytest.raises(sftc.UIOExistenceError, match="no unknown input observer exists") as exc:
        sftc.design_uio(paper_sys, Dd=PAPER_DD, region=sftc.Disk(0.1, 0.01))
    rep = exc.value.report
    assert isinstance(exc.value, ValueError)
    np.testing.assert_allclose(np.sort(rep.unobservable_modes.real),
                               [0.23128939, 0.99961061, 1.0], atol=1e-7)


def test_paper_gain_uncertified_with_warning(paper_sys):
    with pytest.warns(sftc.CertificateWarning, match="poles of F not inside"):
        obs = sftc.observer_from_gain(paper_sys, PAPER_L1, region=sftc.Disk(0.1, 0.01))
    np.testing.assert_allclose(np.sort(obs.poles().real), [0.1, 0.2313, 0.9996, 1.0], atol=1e-4)
    assert not obs.certificate.ok
    assert obs.P is None  # (F - 0.1 I)/0.01 is not Schur: no Lyapunov matrix exists
    # L = L1 + F H vanishes identically: the residual (55) is blind (NOTES section 1)
    np.testing.assert_allclose(obs.L, 0, atol=1e-12)
    assert "NOT certified" in repr(obs)


# ------------------------------------------------------------------------ two sensors
@pytest.mark.parametrize("Dd", [None, PAPER_DD])
@pytest.mark.parametrize("region", [sftc.Disk(0.5, 0.45), sftc.Disk(0.6, 0.35)])
def test_two_sensors_certified(two_sensor_sys, Dd, region):
    obs = sftc.design_uio(two_sensor_sys, Fs=TWO_SENSOR_FS, Dd=Dd, region=region)
    cert = obs.certificate
    assert cert.ok and not cert.failures
    assert np.all(region.distance(obs.poles()) < 1)
    assert np.all(np.linalg.eigvalsh(obs.P) > 0)
    # what is certified: each equilibrated LMI D M D (unit diagonal) has max eig <= -margin
    mats = lmi_values(lmi_data(obs.descriptor, obs.H)[1], obs.P, obs.L1, region=region,
                      gamma=obs.gamma, with_disturbance=Dd is not None)
    assert set(mats) == set(cert.lmi_max_eig)
    for name, M in mats.items():
        equi = cert.lmi_max_eig_equilibrated[name]
        assert equi <= -cert.margin
        # hence, exactly, x'Mx = y'(DMD)y <= equi |y|^2 <= equi min|M_ii| |x|^2 with
        # y = D^-1 x, so lambda_max(M) <= equi min|M_ii| < 0. The raw eigenvalue that
        # eigvalsh computes (backward stable: an eigenvalue of M + E, ||E||_2 <= O(n) eps
        # ||M||_2) can lie above that by n eps ||M||_2: here ||M||_2 ~ 1e6 and the exact
        # bound ~ -1e-13, so it may be a rounding error above 0 (1.7e-13 seen).
        bound = equi * np.min(np.abs(np.diag(M))) + \
            len(M) * np.finfo(float).eps * np.linalg.norm(M, 2)
        assert cert.lmi_max_eig[name] <= bound, name
    aug = obs.descriptor
    np.testing.assert_allclose(obs.Sigma @ aug.E + obs.H @ aug.C, np.eye(4), atol=1e-12)
    np.testing.assert_allclose(obs.Sigma @ aug.G, 0, atol=1e-12)
    # (26) from the descriptor, not from the observer's own formulas
    F = (np.eye(4) - obs.H @ aug.C) @ aug.A - obs.L1 @ aug.C
    np.testing.assert_allclose(obs.F, F, atol=1e-12)
    np.testing.assert_allclose(obs.L, obs.L1 + F @ obs.H, atol=1e-12)
    if Dd is None:
        assert obs.gamma is None and set(cert.lmi_max_eig) == {"(32)"}
    else:
        assert obs.gamma > 0 and set(cert.lmi_max_eig) == {"(31)", "(32)"}


def test_two_sensors_error_converges_for_arbitrary_fault(two_sensor_sys):
    obs = sftc.design_uio(two_sensor_sys, Fs=TWO_SENSOR_FS, region=sftc.Disk(0.5, 0.45))
    rng = np.random.default_rng(0)
    T = 400
    u = np.sin(np.arange(T) * 0.05)[None, :]
    s = np.cumsum(rng.standard_normal((1, T)), axis=1)  # random-walk fault, arbitrary size
    X, Y = simulate_plant(two_sensor_sys, TWO_SENSOR_FS, u, s, x0=[0.5, -1.0, 2.0])
    res = obs.estimate(Y, u)
    xhat = res.outputs[:3]
    shat = res.outputs[3]
    err0 = np.abs(X[:, 0] - xhat[:, 0]).max()
    assert err0 > 0.1  # the observer started wrong
    np.testing.assert_allclose(xhat[:, -50:], X[:, -50:], atol=1e-8)
    np.testing.assert_allclose(shat[-50:], s[0, -50:], atol=1e-8)
    # the residual (55) carries the estimation error only
    r = res.outputs[-2:]
    np.testing.assert_allclose(r[:, -50:], 0, atol=1e-8)


def test_gamma_bound_holds_in_simulation(two_sensor_sys):
    """||e_y||_2 <= gamma ||d||_2 from zero initial error (the meaning of (31))."""
    obs = sftc.design_uio(two_sensor_sys, Fs=TWO_SENSOR_FS, Dd=PAPER_DD,
                          region=sftc.Disk(0.5, 0.45))
    rng = np.random.default_rng(5)
    T = 3000
    d = rng.standard_normal((1, T))
    u = np.zeros((1, T))
    s = np.ones((1, T))
    X, Y = simulate_plant(two_sensor_sys, TWO_SENSOR_FS, u, s, np.zeros(3), d=d, Dd=PAPER_DD)
    z0 = np.r_[np.zeros(3), 1.0] - obs.H @ Y[:, 0]  # exact initial estimate
    res = obs.estimate(Y, u, initial_state=z0)
    ey = Y - res.outputs[4:6]
    assert np.linalg.norm(ey) <= obs.gamma * np.linalg.norm(d)
    assert np.linalg.norm(ey) > 0.01 * obs.gamma * np.linalg.norm(d)  # not vacuous


def test_smaller_gamma_than_optimum_is_infeasible(two_sensor_sys):
    region = sftc.Disk(0.5, 0.45)
    best = sftc.design_uio(two_sensor_sys, Fs=TWO_SENSOR_FS, Dd=PAPER_DD, region=region)
    with pytest.raises(sftc.InfeasibleDesignError, match="could not be certified") as exc:
        sftc.design_uio(two_sensor_sys, Fs=TWO_SENSOR_FS, Dd=PAPER_DD, region=region,
                        gamma=best.gamma * 0.5)
    err = exc.value
    assert err.solver == "cvxpy/CLARABEL" and err.status
    assert err.best_margin is not None and err.best_margin < 0
    # a looser fixed gamma is accepted and certified at that value
    ok = sftc.design_uio(two_sensor_sys, Fs=TWO_SENSOR_FS, Dd=PAPER_DD, region=region,
                         gamma=best.gamma * 2)
    assert ok.certificate.ok and ok.gamma == pytest.approx(best.gamma * 2)


def test_certificate_rejects_tampered_solutions(two_sensor_sys):
    obs = sftc.design_uio(two_sensor_sys, Fs=TWO_SENSOR_FS, Dd=PAPER_DD,
                          region=sftc.Disk(0.5, 0.45))
    kw = dict(region=sftc.Disk(0.5, 0.45))
    good = certify(obs, **kw)
    assert good.ok and good.gamma == obs.gamma and set(good.lmi_max_eig) == {"(31)", "(32)"}
    bad_gamma = certify(obs, **kw, gamma=obs.gamma / 3)
    assert not bad_gamma.ok and any("(31)" in f for f in bad_gamma.failures)
    bad_P = certify(obs, **kw, P=-obs.P)
    assert not bad_P.ok and any("P not positive definite" in f for f in bad_P.failures)
    zero_gain = sftc.UnknownInputObserver(obs.descriptor, obs.L1 * 0, obs.H, P=obs.P,
                                          gamma=obs.gamma)
    bad_L1 = certify(zero_gain, **kw)
    assert not bad_L1.ok and any("poles" in f for f in bad_L1.failures)
    other_H = sftc.UnknownInputObserver(obs.descriptor, obs.L1, obs.H + 1.0, P=obs.P,
                                        gamma=obs.gamma)
    assert any("Sigma E + H C - I" in f for f in certify(other_H, **kw).failures)


def _tampered(obs, **attrs):
    """A copy of ``obs`` whose run-time matrices were changed after construction."""
    import copy

    bad = copy.copy(obs)
    for k, v in attrs.items():
        setattr(bad, k, v)
    return bad


@pytest.mark.parametrize("attr, name", [("L2", "L2 - F H"), ("L", "L - L1 - L2"),
                                        ("F", "Sigma A - L1 C - F")])
def test_certificate_checks_the_observers_own_L2_L_and_F(two_sensor_sys, attr, name):
    """(26) against the matrices the observer runs with (the old check compared a
    recomputed L2 with itself and could not fail)."""
    obs = sftc.design_uio(two_sensor_sys, Fs=TWO_SENSOR_FS, region=sftc.Disk(0.5, 0.45))
    region = sftc.Disk(0.5, 0.45)
    assert certify(obs, region=region).structure[name] == 0.0
    bad = _tampered(obs, **{attr: getattr(obs, attr) + 1e-3})
    cert = certify(bad, region=region)
    assert not cert.ok
    assert cert.failures == (f"condition (26) violated: ||{name}|| = {cert.structure[name]:.3g}",)


def test_certify_recomputes_from_the_observer_not_from_its_caller(two_sensor_sys):
    """The review's case: the data of one valid H with another valid H. certify takes
    nothing but the observer, so the LMIs checked are always those of its own H."""
    region = sftc.Disk(0.5, 0.45)
    H1 = np.zeros((4, 2)); H1[3, 0] = 1.0           # H Fs = G_bar, first choice
    H2 = H1.copy(); H2[0, 1] = 1.0                   # another solution of H Fs = G_bar
    o1 = sftc.design_uio(two_sensor_sys, Fs=TWO_SENSOR_FS, H=H1, region=region)
    # the gain of the H1 design, used with H2: a different F, poles leave the disk
    o2 = sftc.UnknownInputObserver(o1.descriptor, o1.L1, H2, P=o1.P)
    assert np.max(region.distance(o2.poles())) > 1
    cert = certify(o2, region=region)
    assert not cert.ok and any("poles of F" in f for f in cert.failures)
    assert any("(32)" in f for f in cert.failures)


def _p_norm(P, M):
    """||P^(1/2) M P^(-1/2)||_2."""
    R = np.linalg.cholesky(P).T
    return np.linalg.norm(R @ M @ np.linalg.inv(R), 2)


def test_certificate_rejects_P_that_fails_32_with_poles_inside(two_sensor_sys):
    """P > 0 and every pole inside the disk, yet (32) fails at that P: the certificate
    must say so (kills the mutation that checks (32) with r instead of r^2)."""
    region = sftc.Disk(0.5, 0.45)
    obs = sftc.design_uio(two_sensor_sys, Fs=TWO_SENSOR_FS, region=region)
    c, r = region.center, region.radius
    M = obs.F - c * np.eye(4)
    assert _p_norm(obs.P, M) < r  # (32) at the designed P
    # P(t) = (1 - t) P + t I: find t with r < ||M||_P(t) < sqrt(r), so that (32) fails
    # with r^2 and would hold with r
    scale = np.trace(obs.P) / 4
    Pt = lambda t: (1 - t) * obs.P + t * scale * np.eye(4)
    assert _p_norm(Pt(1.0), M) > np.sqrt(r)
    lo, hi = 0.0, 1.0
    for _ in range(60):
        mid = (lo + hi) / 2
        if _p_norm(Pt(mid), M) < (r + np.sqrt(r)) / 2:
            lo = mid
        else:
            hi = mid
    P = Pt(lo)
    assert r * 1.01 < _p_norm(P, M) < np.sqrt(r) * 0.99
    assert np.all(np.linalg.eigvalsh(P) > 0) and np.all(region.distance(obs.poles()) < 1)
    cert = certify(obs, region=region, P=P)
    assert not cert.ok
    assert len(cert.failures) == 1 and cert.failures[0].startswith("LMI (32)")


def test_certify_default_P_is_the_disk_lyapunov_solution(two_sensor_sys):
    region = sftc.Disk(0.5, 0.45)
    obs = sftc.design_uio(two_sensor_sys, Fs=TWO_SENSOR_FS, region=region)
    bare = sftc.UnknownInputObserver(obs.descriptor, obs.L1, obs.H)  # no P, no gamma
    cert = certify(bare, region=region)
    assert cert.ok and set(cert.lmi_max_eig) == {"(32)"}
    Phi = (obs.F - region.center * np.eye(4)) / region.radius
    from sftc.lmi.certificate import disk_lyapunov_P
    from sftc.lmi.theorems import lmi_data
    P = disk_lyapunov_P(lmi_data(obs.descriptor, obs.H)[1], obs.F, region)
    # Phi^T P Phi - P = -D^-2 with D the diagonal balancing (powers of two)
    R = Phi.T @ P @ Phi - P
    d = 1.0 / np.sqrt(-np.diag(R))
    np.testing.assert_allclose(R * d[:, None] * d[None, :], -np.eye(4), atol=1e-9)
    np.testing.assert_allclose(np.log2(d), np.round(np.log2(d)), atol=1e-9)
    # a smaller disk that excludes a pole: no Lyapunov matrix, not certified
    tight = sftc.Disk(0.5, 0.9 * np.max(np.abs(obs.poles() - 0.5)))
    cert = certify(bare, region=tight)
    assert not cert.ok and "no Lyapunov matrix P" in cert.failures


@pytest.mark.parametrize("bad, exc, match", [
    (dict(observer=np.eye(2)), TypeError, "observer must be an sftc.UnknownInputObserver"),
    (dict(P=np.eye(3)), ValueError, "P has the wrong shape"),
    (dict(gamma=-1.0), ValueError, "gamma must be a finite positive number"),
    (dict(region=(0.5, 0.3)), TypeError, "region must be an sftc.Disk"),
    (dict(margin=0.0), ValueError, "margin must be a finite positive number"),
])
def test_certify_bad_arguments(two_sensor_sys, bad, exc, match):
    obs = sftc.design_uio(two_sensor_sys, Fs=TWO_SENSOR_FS, Dd=PAPER_DD,
                          region=sftc.Disk(0.5, 0.45))
    kw = dict(observer=obs, region=sftc.Disk(0.5, 0.45))
    kw.update(bad)
    with pytest.raises(exc, match=match):
        certify(kw.pop("observer"), **kw)


def test_certify_gamma_without_disturbance_refused(two_sensor_sys):
    obs = sftc.design_uio(two_sensor_sys, Fs=TWO_SENSOR_FS, region=sftc.Disk(0.5, 0.45))
    with pytest.raises(ValueError, match="gamma was given but there is no disturbance"):
        certify(obs, region=sftc.Disk(0.5, 0.45), gamma=1.0)


# ------------------------------------------------------------------------- back-ends
@pytest.mark.picos
@pytest.mark.parametrize("Dd", [None, PAPER_DD])
def test_backends_agree(two_sensor_sys, Dd):
    pytest.importorskip("picos")
    region = sftc.Disk(0.6, 0.35)
    results = [sftc.design_uio(two_sensor_sys, Fs=TWO_SENSOR_FS, Dd=Dd, region=region,
                               backend=b, solver=s)
               for b, s in [("cvxpy", "CLARABEL"), ("picos", "CVXOPT"), ("cvxpy", "SCS")]]
    for obs in results:
        assert obs.certificate.ok
        assert np.all(region.distance(obs.poles()) < 1)
    assert {o.certificate.backend for o in results} == {"cvxpy", "picos"}
    if Dd is not None:
        gammas = [o.gamma for o in results]
        np.testing.assert_allclose(gammas, gammas[0], rtol=1e-3)


def test_missing_backend_names_the_extra(two_sensor_sys, monkeypatch):
    import sftc.lmi.backends as backends

    def fail(module, extra):
        raise sftc.BackendUnavailableError(f"install it with: pip install 'sftc[{extra}]'")

    monkeypatch.setattr(backends, "require", fail)
    with pytest.raises(ImportError, match=r"sftc\[picos\]"):
        sftc.design_uio(two_sensor_sys, Fs=TWO_SENSOR_FS, backend="picos")


# ----------------------------------------------------------------------- DPP sweeps
def test_sweep_reuses_compiled_problem(two_sensor_sys):
    prob = sftc.UIODesignProblem(two_sensor_sys, Fs=TWO_SENSOR_FS, Dd=PAPER_DD)
    region = sftc.Disk(0.5, 0.45)
    best = prob.solve(region=region)
    for factor in (1.5, 2.0, 4.0, 8.0):
        obs = prob.solve(region=region, gamma=best.gamma * factor)
        assert obs.certificate.ok
    # one compiled problem for "gamma free", one for "gamma fixed", at most one for the
    # refinement's phase-1 probes: the sweep compiles nothing new
    n = len(prob.backend._cache)
    assert n <= 3
    keys = {k[:5] for k in prob.backend._cache}
    assert {(1, True, True, False, "design"), (1, True, False, False, "design")} <= keys
    gammas = [prob.solve(region=sftc.Disk(0.5, r)).gamma for r in (0.45, 0.4, 0.35)]
    assert gammas == sorted(gammas)
    assert len(prob.backend._cache) == n


# ------------------------------------------------------------------------- Lipschitz
def _pendulum_like():
    Ts = 0.01
    A = np.array([[1.0, Ts], [-2 * Ts, 1 - 0.5 * Ts]])
    sys = ct.ss(A, [[0.0], [Ts]], [[1.0, 0.0], [1.0, 0.0]], 0, dt=Ts)
    a = 0.8
    phi = lambda x, u: np.array([0.0, Ts * a * np.sin(x[0])])  # Lipschitz Ts * a
    return sys, phi, Ts * a


def test_lipschitz_design_certified_and_error_contracts():
    sys, phi, zeta = _pendulum_like()
    obs = sftc.design_uio(sys, Fs=[[1.0], [0.0]], lipschitz=zeta, nonlinearity=phi,
                          region=sftc.Disk(0.5, 0.45))
    assert isinstance(obs, sftc.LipschitzUIO)
    assert obs.certificate.ok and set(obs.certificate.lmi_max_eig) == {"(45)", "(46)"}
    assert obs.epsilon > 0
    T = 1500
    u = np.sin(np.arange(T) * 0.01)[None, :]
    s = np.where(np.arange(T) > 300, 0.7, 0.0)[None, :]
    X, Y = simulate_plant(sys, [[1.0], [0.0]], u, s, x0=[1.0, 0.0], phi=phi)
    res = obs.estimate(Y, u)
    e = np.vstack([X, s]) - res.outputs[:3]
    # V = e' P e contracts: error down by orders of magnitude
    assert np.linalg.norm(e[:, -1]) < 1e-6 * np.linalg.norm(e[:, 0])
    # the linear observer, which ignores phi, keeps a bias: phi matters
    lin = sftc.design_uio(sys, Fs=[[1.0], [0.0]], region=sftc.Disk(0.5, 0.45))
    e_lin = np.vstack([X, s]) - lin.estimate(Y, u).outputs[:3]
    assert np.abs(e_lin[:, -200:]).max() > 100 * np.abs(e[:, -200:]).max()


def test_lipschitz_too_large_refused_with_largest_zeta():
    sys, phi, _ = _pendulum_like()
    with pytest.raises(sftc.InfeasibleDesignError, match="largest zeta") as exc:
        sftc.design_uio(sys, Fs=[[1.0], [0.0]], lipschitz=0.5, nonlinearity=phi,
                        region=sftc.Disk(0.5, 0.45))
    zmax = exc.value.checks["largest_feasible_lipschitz"]
    assert 0 < zmax < 0.5
    # the reported value is feasible
    assert sftc.design_uio(sys, Fs=[[1.0], [0.0]], lipschitz=zmax * 0.9, nonlinearity=phi,
                           region=sftc.Disk(0.5, 0.45)).certificate.ok


def test_problem_methods_check_their_arguments(two_sensor_sys):
    sys, phi, _ = _pendulum_like()
    prob = sftc.UIODesignProblem(sys, Fs=[[1.0], [0.0]], lipschitz=0.01, nonlinearity=phi)
    region = sftc.Disk(0.5, 0.45)
    for steps in (0, -3, 2.5, "a", True):
        with pytest.raises(ValueError, match=r"steps must be a positive int \(bisection steps\)"):
            prob.largest_feasible_lipschitz(region, steps=steps)
    with pytest.raises(ValueError, match="epsilon must be a finite positive number; found -1.0"):
        prob.largest_feasible_lipschitz(region, epsilon=-1.0)
    lin = sftc.UIODesignProblem(two_sensor_sys, Fs=TWO_SENSOR_FS, Dd=PAPER_DD)
    with pytest.raises(ValueError, match="gamma must be a finite positive number; found -1.0"):
        lin.best_margin(region, gamma=-1.0)


# ------------------------------------------------------------------------ bad input
@pytest.mark.parametrize("kwargs, exc, match", [
    (dict(gamma=-1.0, Dd=PAPER_DD), ValueError, "gamma must be a finite positive number; found -1.0"),
    (dict(gamma=1.0), ValueError, "gamma was given but there is no disturbance"),
    (dict(lipschitz=-0.1, nonlinearity=lambda x, u: x), ValueError, "lipschitz must be a finite"),
    (dict(lipschitz=0.1), ValueError, "lipschitz was given without nonlinearity"),
    (dict(nonlinearity=lambda x, u: x), ValueError, "nonlinearity was given without lipschitz"),
    (dict(nonlinearity=3, lipschitz=0.1), TypeError, "nonlinearity must be callable"),
    (dict(epsilon=1.0), ValueError, "epsilon is the multiplier of Theorem 2"),
    (dict(backend="mosek"), ValueError, "backend must be one of 'cvxpy', 'picos'; found 'mosek'"),
    (dict(solver="GUROBI"), ValueError, "solver for backend 'cvxpy' must be one of"),
    (dict(bogus=1), TypeError, r"design_uio\(\) got unexpected keyword argument\(s\): bogus"),
    (dict(region=(0.5, 0.2)), TypeError, "region must be an sftc.Disk"),
    (dict(margin=0.0), ValueError, "margin must be a finite positive number"),
    (dict(max_iters=0), ValueError, "max_iters must be a positive integer"),
    (dict(time_limit=-1), ValueError, "time_limit must be a finite positive number"),
])
def test_bad_arguments(two_sensor_sys, kwargs, exc, match):
    kwargs.setdefault("Fs", TWO_SENSOR_FS)
    with pytest.raises(exc, match=match):
        sftc.design_uio(two_sensor_sys, **kwargs)


@pytest.mark.parametrize("args, match", [
    ((0.9, 0.2), r"inside the open unit disk .* found Disk\(center=0.9, radius=0.2\)"),
    ((0.0, 0.0), "Disk radius must be positive; found 0.0"),
    ((0.0, -1.0), "Disk radius must be positive; found -1.0"),
    ((np.nan, 0.1), "Disk center must be finite"),
])
def test_bad_disk(args, match):
    with pytest.raises(ValueError, match=match):
        sftc.Disk(*args)


def test_observer_from_gain_bad_gain(two_sensor_sys):
    with pytest.raises(ValueError, match=r"L1 has the wrong shape: expected 4 x 2, found 4 x 1"):
        sftc.observer_from_gain(two_sensor_sys, np.ones((4, 1)), Fs=TWO_SENSOR_FS)
    with pytest.raises(TypeError, match=r"observer_from_gain\(\) got unexpected keyword"):
        sftc.observer_from_gain(two_sensor_sys, np.ones((4, 2)), Fs=TWO_SENSOR_FS, foo=1)


def test_observer_from_gain_certifies_a_good_gain(two_sensor_sys):
    designed = sftc.design_uio(two_sensor_sys, Fs=TWO_SENSOR_FS, region=sftc.Disk(0.5, 0.45))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        again = sftc.observer_from_gain(two_sensor_sys, designed.L1, Fs=TWO_SENSOR_FS,
                                        region=sftc.Disk(0.5, 0.45))
    assert again.certificate.ok
    np.testing.assert_allclose(again.F, designed.F)


def test_gamma_bisection_fallback_certifies_near_the_optimum(two_sensor_sys):
    """The fallback used when minimising gamma fails numerically (seen on ~1 % of random
    systems): a max-margin point, then a bisection over fixed-gamma solves."""
    prob = sftc.UIODesignProblem(two_sensor_sys, Fs=TWO_SENSOR_FS, Dd=PAPER_DD)
    region = sftc.Disk(0.5, 0.45)
    best = prob.solve(region=region).gamma
    obs = prob._gamma_bisection(region, prob.conditions(region), None)
    assert obs.certificate.ok
    assert best * (1 - 1e-6) <= obs.gamma <= best * 1.05
    assert "max-margin point" in obs.certificate.notes[0]
    lo, hi = obs.certificate.gamma_bracket
    assert hi == obs.gamma and lo < hi <= lo * 1.01
    assert "gamma refined over" in obs.certificate.notes[1]


def test_certificate_rejects_a_tampered_epsilon_on_a_theorem_2_design():
    sys, phi, zeta = _pendulum_like()
    region = sftc.Disk(0.5, 0.45)
    obs = sftc.design_uio(sys, Fs=[[1.0], [0.0]], lipschitz=zeta, nonlinearity=phi,
                          region=region)
    assert certify(obs, region=region).ok and certify(obs, region=region).epsilon == obs.epsilon
    for eps in (obs.epsilon * 1e4, obs.epsilon * 1e-4):
        cert = certify(obs, region=region, epsilon=eps)
        assert not cert.ok and cert.failures[0].startswith("LMI (45)"), eps
    # the Lipschitz constant is part of what is certified: a larger one fails
    bigger = sftc.LipschitzUIO(obs.descriptor, obs.L1, obs.H, nonlinearity=phi,
                               lipschitz=zeta * 50, epsilon=obs.epsilon, P=obs.P)
    assert not certify(bigger, region=region).ok


@pytest.mark.parametrize("excess", [5e-9, 0.0, -5e-10])
def test_pole_on_the_region_boundary_is_not_inside(two_sensor_sys, excess):
    """A pole at normalised distance 1 - 5e-10 .. 1 + 5e-9 is within the margin 1e-9 of
    the boundary: the pole check itself must fail, whatever (32) says."""
    obs = sftc.design_uio(two_sensor_sys, Fs=TWO_SENSOR_FS, region=sftc.Disk(0.5, 0.45))
    reach = float(np.max(np.abs(obs.poles() - 0.5)))
    edge = sftc.Disk(0.5, reach / (1 + excess))
    cert = certify(obs, region=edge)
    assert cert.pole_distance == pytest.approx(1 + excess, abs=1e-12)
    assert any(f.startswith("poles of F not inside") for f in cert.failures)
