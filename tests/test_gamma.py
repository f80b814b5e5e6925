"""The certified gamma: near-optimal (refinement to a stated tolerance), pinned against an
independent frequency-domain value, the same on two back-ends; back-end failure modes."""

import warnings

import numpy as np
import pytest

import sftc
import sftc.lmi.backends as backends
from conftest import PAPER_DD, TWO_SENSOR_FS
from random_problems import random_problem


def hinf_grid(obs, npts=4001):
    """max over a frequency grid of the largest singular value of
    C_bar (zI - F)^-1 Sigma D_d: a lower bound of the l2 gain d -> e_y, no LMI involved."""
    aug = obs.descriptor
    SD, nb = obs.Sigma @ aug.Dd, obs.F.shape[0]
    return max(np.linalg.svd(aug.C @ np.linalg.solve(np.exp(1j * w) * np.eye(nb) - obs.F, SD),
                             compute_uv=False)[0] for w in np.linspace(0, np.pi, npts))


def _cases(two_sensor_sys):
    cases = [(two_sensor_sys, TWO_SENSOR_FS, PAPER_DD, sftc.Disk(0.5, 0.45)),
             (two_sensor_sys, TWO_SENSOR_FS, PAPER_DD, sftc.Disk(0.6, 0.35))]
    return cases + [random_problem(seed) for seed in range(4)]


def test_gamma_within_tolerance_and_97_percent_not_certifiable(two_sensor_sys):
    for sys, Fs, Dd, region in _cases(two_sensor_sys):
        obs = sftc.design_uio(sys, Fs=Fs, Dd=Dd, region=region)
        lo, hi = obs.certificate.gamma_bracket
        assert hi == obs.gamma and lo < hi <= lo * 1.01 * (1 + 1e-12)
        assert any("gamma refined" in note for note in obs.certificate.notes)
        with pytest.raises(sftc.InfeasibleDesignError):
            sftc.design_uio(sys, Fs=Fs, Dd=Dd, region=region, gamma=0.97 * obs.gamma)


@pytest.mark.parametrize("seed", range(6))
def test_gamma_pinned_against_frequency_domain_gain(seed):
    """For the unit disk, (32) adds nothing to (31) and the optimal gamma is the smallest
    H-infinity norm over the gains; the certified gamma must bound the observer's own
    gain (computed on a frequency grid) and exceed it by a few percent at most."""
    sys, Fs, Dd, _ = random_problem(seed)
    obs = sftc.design_uio(sys, Fs=Fs, Dd=Dd, region=sftc.Disk(0.0, 1.0))
    g = hinf_grid(obs)
    assert g <= obs.gamma <= 1.02 * g


def test_refinement_recovers_from_an_inflated_first_point(two_sensor_sys, monkeypatch):
    """The review's failure: the minimisation stops (optimal_inaccurate) at a gamma ten
    times the optimum. The point stays certifiable at that gamma (LMI (31) is monotone in
    gamma); the refinement must bring it back within the tolerance."""
    region = sftc.Disk(0.5, 0.45)
    best = sftc.design_uio(two_sensor_sys, Fs=TWO_SENSOR_FS, Dd=PAPER_DD, region=region)
    _inflate_first_point(monkeypatch)
    first = sftc.design_uio(two_sensor_sys, Fs=TWO_SENSOR_FS, Dd=PAPER_DD, region=region,
                            gamma_rtol=None)
    assert first.gamma == pytest.approx(10 * best.gamma, rel=1e-6)
    obs = sftc.design_uio(two_sensor_sys, Fs=TWO_SENSOR_FS, Dd=PAPER_DD, region=region)
    assert obs.certificate.ok
    assert obs.gamma == pytest.approx(best.gamma, rel=0.011)
    lo, hi = obs.certificate.gamma_bracket
    assert hi <= lo * 1.01 * (1 + 1e-12)


@pytest.mark.slow
def test_clarabel_and_cvxopt_agree_on_random_problems():
    """Each back-end's gamma is within 1 % above its own smallest certifiable gamma; the
    two back-ends' smallest certifiable gammas differ by their accuracy near the boundary
    (measured at most 1.1 % on seeds 0-11), so 1.5 % is asserted."""
    pytest.importorskip("cvxopt")
    for seed in range(6):
        sys, Fs, Dd, region = random_problem(seed)
        g = [sftc.design_uio(sys, Fs=Fs, Dd=Dd, region=region, solver=s).gamma
             for s in ("CLARABEL", "CVXOPT")]
        assert g[0] == pytest.approx(g[1], rel=0.015), seed


def test_design_captures_solver_warnings_in_the_notes():
    """Seed 7: CLARABEL's minimisation stops at optimal_inaccurate and cvxpy warns
    "Solution may be inaccurate"; design_uio prints none of it, the notes summarise it."""
    sys, Fs, Dd, region = random_problem(7)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        obs = sftc.design_uio(sys, Fs=Fs, Dd=Dd, region=region)
    assert obs.certificate.ok
    assert not [w for w in caught if "inaccurate" in str(w.message)]
    notes = " ".join(obs.certificate.notes)
    assert "solver warnings of internal attempts" in notes and "may be inaccurate" in notes
    # without the capture cvxpy does warn on this problem (the test is not vacuous)
    prob = sftc.UIODesignProblem(sys, Fs=Fs, Dd=Dd)
    with pytest.warns(UserWarning, match="inaccurate"):
        import cvxpy as cp
        T, info, sdata = prob._variants(region, prob.conditions(region))[0]
        spec = backends.SDPSpec(sdata, 1, True, True, False, "design")
        built = prob.backend._build(spec)
        built["par"]["center"].value = region.center
        built["par"]["radius_sq"].value = region.radius ** 2
        built["par"]["delta"].value = 1e-6
        built["problem"].solve(solver="CLARABEL", max_iter=500)


def _margin_spec():
    from sftc.lmi.theorems import LMIData

    return backends.SDPSpec(LMIData(SA=[[0.5]], C=[[1.0]], SDd=np.zeros((1, 0))), 1, False,
                            True, False, "margin")


def test_cvxpy_solver_error_is_a_failed_attempt_without_stale_values(monkeypatch):
    import cvxpy as cp

    backend = backends.CvxpyBackend()
    spec = _margin_spec()
    good = backend.solve(spec, center=0.0, radius_sq=0.25, delta=0.0)
    assert good["status"] == "optimal" and good["P"] is not None
    built = next(iter(backend._cache.values()))

    def boom(*args, **kwargs):
        raise cp.error.SolverError("mocked failure")

    monkeypatch.setattr(built["problem"], "solve", boom)
    res = backend.solve(spec, center=0.0, radius_sq=0.16, delta=0.0)
    assert res["status"] == "solver_error: SolverError: mocked failure"
    assert res["P"] is None and res["Q"] is None and res["t"] is None
    assert built["P"].value is None  # cleared before the solve, not left from the last


def test_design_with_a_failing_solver_raises_not_returns(two_sensor_sys, monkeypatch):
    import cvxpy as cp

    def boom(self, *args, **kwargs):
        raise cp.error.SolverError("mocked failure")

    monkeypatch.setattr(cp.Problem, "solve", boom)
    with pytest.raises(sftc.InfeasibleDesignError, match="no point was returned") as exc:
        sftc.design_uio(two_sensor_sys, Fs=TWO_SENSOR_FS, Dd=PAPER_DD,
                        region=sftc.Disk(0.5, 0.45))
    assert exc.value.status.startswith("solver_error")


@pytest.mark.picos
def test_picos_solver_error_is_a_failed_attempt(monkeypatch):
    picos = pytest.importorskip("picos")
    backend = backends.PicosBackend()

    def boom(self, *args, **kwargs):
        raise picos.SolutionFailure(1, "mocked failure")

    monkeypatch.setattr(picos.Problem, "solve", boom)
    res = backend.solve(_margin_spec(), center=0.0, radius_sq=0.25, delta=0.0)
    assert res["status"].startswith("solver_error") and res["P"] is None


def test_gamma_rtol_validated(two_sensor_sys):
    with pytest.raises(ValueError, match="gamma_rtol must be a finite positive number"):
        sftc.design_uio(two_sensor_sys, Fs=TWO_SENSOR_FS, Dd=PAPER_DD, gamma_rtol=0.0)


def _inflate_first_point(monkeypatch, factor=10.0):
    """The minimisation stops (optimal_inaccurate) at ``factor`` times its gamma."""
    orig = backends.CvxpyBackend.solve

    def inflated(self, spec, **kw):
        res = orig(self, spec, **kw)
        if spec.gamma_free and res["gamma"] is not None:
            res = dict(res, gamma=factor * res["gamma"], status="optimal_inaccurate")
        return res

    monkeypatch.setattr(backends.CvxpyBackend, "solve", inflated)


@pytest.mark.parametrize("cap", [3, 10])
def test_refinement_stopped_at_its_cap_reports_a_true_bracket(two_sensor_sys, monkeypatch,
                                                              cap):
    """From a first point 10x the optimum, the step-down phase needs about 8 solves
    (log 10 / log 1.01 = 231 = 2^8 - 1 steps of 1 %, doubling): a cap of 3 stops it with
    every probe certified (no lower end), a cap of 10 in the bisection with a gap above
    the tolerance. The certificate must say so, and its bracket must hold: ``hi`` is the
    certified gamma; ``lo`` is below the smallest gamma the full refinement certifies
    (an independent run with the default cap), and a design at ``lo`` is refused."""
    import sftc.design as design

    region = sftc.Disk(0.5, 0.45)
    kw = dict(Fs=TWO_SENSOR_FS, Dd=PAPER_DD, region=region)
    full = sftc.design_uio(two_sensor_sys, gamma_rtol=1e-3, **kw)
    assert full.certificate.gamma_rtol_reached is True
    f_lo, f_hi = full.certificate.gamma_bracket
    _inflate_first_point(monkeypatch)
    monkeypatch.setattr(design, "_MAX_REFINE_SOLVES", cap)
    obs = sftc.design_uio(two_sensor_sys, **kw)
    cert = obs.certificate
    assert cert.ok and cert.gamma_rtol == 0.01 and cert.gamma_rtol_reached is False
    lo, hi = cert.gamma_bracket
    assert hi == obs.gamma == cert.gamma
    assert "NOT within" in str(cert) and "cap" in " ".join(cert.notes)
    assert cert.as_dict()["gamma_rtol_reached"] is False
    if cap == 3:
        # 1 + 2 + 4 steps of log(1.01): hi = 10 x first / 1.01^7, still far above
        assert lo is None and hi > 5 * f_hi
        assert "none found" in str(cert)
    else:
        assert lo is not None and hi > lo * 1.01  # a gap above the tolerance
        # a true bracket of the smallest certifiable gamma (within the accuracy of the
        # full refinement's own bracket, 0.1 %)
        assert lo <= f_hi and hi >= f_lo
        with pytest.raises(sftc.InfeasibleDesignError):
            sftc.design_uio(two_sensor_sys, gamma=lo, **kw)


def test_refinement_within_its_cap_says_the_tolerance_holds(two_sensor_sys):
    obs = sftc.design_uio(two_sensor_sys, Fs=TWO_SENSOR_FS, Dd=PAPER_DD,
                          region=sftc.Disk(0.5, 0.45))
    cert = obs.certificate
    lo, hi = cert.gamma_bracket
    assert cert.gamma_rtol == 0.01 and cert.gamma_rtol_reached is (hi <= lo * 1.01)
    assert cert.gamma_rtol_reached and "within 1.00%" in str(cert)
    fixed = sftc.design_uio(two_sensor_sys, Fs=TWO_SENSOR_FS, Dd=PAPER_DD,
                            region=sftc.Disk(0.5, 0.45), gamma=2 * obs.gamma)
    assert fixed.certificate.gamma_rtol is None and fixed.certificate.gamma_rtol_reached is None
