"""The design SDPs handed to CLARABEL directly (sftc.lmi.direct) against cvxpy."""

import clarabel
import numpy as np
import pytest

import sftc
from sftc.design import _spec_region
from sftc.lmi.backends import CvxpyBackend, SDPSpec
from sftc.lmi.direct import ClarabelDirect, svec
from random_problems import random_problem

# CLARABEL's feasibility tolerance: both paths solve with its default settings
TOL_FEAS = clarabel.DefaultSettings().tol_feas


def test_svec_is_the_trace_inner_product():
    rng = np.random.default_rng(0)
    for n in (1, 2, 5):
        A, B = rng.standard_normal((2, n, n))
        A, B = A + A.T, B + B.T
        assert svec(A) @ svec(B) == pytest.approx(np.trace(A @ B), rel=1e-12)
        assert svec(A).size == n * (n + 1) // 2


def _variant(prob, region):
    T, info, sdata = prob._variants(region, prob.conditions(region))[0]
    return info, sdata


def _specs(prob, region, info, sdata):
    """(spec, gamma) for each mode: margin, minimum gamma, fixed-gamma feasibility and
    phase 1 around the certified gamma (scaled coordinates)."""
    g = prob.solve(region=region, gamma_rtol=None).gamma / info["gamma0"]
    mk = lambda free, mode: SDPSpec(sdata, prob.theorem, True, free, prob.theorem == 2,  # noqa: E731
                                    mode, region=_spec_region(region))
    return [(mk(True, "margin"), None), (mk(True, "design"), None),
            (mk(False, "design"), 1.1 * g), (mk(False, "phase1"), 0.99 * g),
            (mk(False, "phase1"), 1.05 * g)]


def _compare(prob, region):
    info, sdata = _variant(prob, region)
    disk = region.inner_disk()
    kw = dict(center=disk.center, radius_sq=disk.radius ** 2, delta=1e-6)
    compared = 0
    for spec, g in _specs(prob, region, info, sdata):
        a = CvxpyBackend().solve(spec, gamma=g, **kw)
        b = ClarabelDirect().solve(spec, gamma=g, **kw)
        assert b["backend"] == "clarabel" and b["solver"] == "CLARABEL"
        if a["P"] is None or b["P"] is None:
            continue
        if spec.mode == "phase1" and max(np.trace(a["P"]), np.trace(b["P"])) > 0.99e4 * len(a["P"]):
            continue  # the bound on trace(P) active: a degenerate optimum (P ill-conditioned)
        if not a["status"] == b["status"] == "optimal":
            continue  # an "optimal_inaccurate" stop: the two may stop at different points
        compared += 1
        # The two paths hand CLARABEL (default settings) the same SDP in two standard
        # forms, so they agree to its accuracy, not to rounding. CLARABEL stops when its
        # residuals are below tol_feas relative to the size of its iterate
        # (||r|| / max(1, ||b|| + ||x|| + ||s||)), which is that of P: an absolute error
        # of about tol_feas lambda_max(P) in every constraint. The margin t is a shift of
        # those eigenvalues, hence an absolute tolerance tol_feas lambda_max(P). gamma is
        # set where the LMIs are tight, along P's small eigenvalues (P >= delta I), where
        # that residual is tol_feas cond(P) relative: a relative tolerance tol_feas
        # cond(P). The minimum gamma is approached with P growing (cond(P) up to 1e5),
        # and the two solves stop about 1e-5 apart there. Measured over seeds 0-39: at
        # most 0.15 of the gamma tolerance and 0.005 of the t tolerance.
        lam = max(np.linalg.eigvalsh(a["P"])[-1], np.linalg.eigvalsh(b["P"])[-1], 1.0)
        cond = max(np.linalg.cond(a["P"]), np.linalg.cond(b["P"]))
        if spec.mode in ("margin", "phase1"):  # the same optimum t*
            assert b["t"] == pytest.approx(a["t"], rel=0, abs=TOL_FEAS * lam), spec.mode
        elif spec.gamma_free:  # the same minimum gamma
            assert b["gamma"] == pytest.approx(a["gamma"], rel=TOL_FEAS * cond), spec.mode
        else:  # a feasible point: every LMI <= -delta I up to the solver's tolerance
            assert b["P"] is not None and np.linalg.eigvalsh(b["P"]).min() > 0
    return compared


def test_direct_agrees_with_cvxpy_on_random_problems():
    compared = sum(_compare(sftc.UIODesignProblem(sys, Fs=Fs, Dd=Dd), region)
                   for sys, Fs, Dd, region in map(random_problem, range(10)))
    assert compared >= 25  # of 50 solves: those both solvers report "optimal"


def test_direct_agrees_with_cvxpy_on_regions_and_theorem_2():
    import control as ct

    # an intersection region (one LMI per member) on five problems: which solves CLARABEL
    # finishes to full accuracy depends on its version (0.6 stops the direct margin solve
    # of seed 2 "AlmostSolved"), so the guard against a vacuous test counts across them
    region = sftc.Disk(0.0, 0.8) & sftc.HalfPlane(0.6) & sftc.Ellipse(0.0, 0.7, 0.5)
    compared = sum(_compare(sftc.UIODesignProblem(sys, Fs=Fs, Dd=Dd), region)
                   for sys, Fs, Dd, _ in map(random_problem, range(5)))
    assert compared >= 5  # of 25 solves (clarabel 0.6: 10, 0.11: 13)
    A = np.array([[0.9, 0.1], [0.0, 0.8]])
    lin = ct.ss(A, [[0.0], [0.1]], [[1.0, 0.0], [1.0, 0.0], [0.0, 1.0]], 0, dt=0.1)
    prob = sftc.UIODesignProblem(lin, Fs=[[1.0], [0.0], [0.0]], Dd=[[0.0], [1.0]],
                                 lipschitz=0.01, nonlinearity=lambda x, u: 0.01 * np.sin(x))
    assert prob.theorem == 2
    assert _compare(prob, sftc.Disk(0.3, 0.6)) >= 4


@pytest.mark.parametrize("seed", range(8))
def test_refinement_with_direct_probes_equals_the_modelling_layer_probes(seed):
    """The refinement decides each fixed-gamma probe by one direct phase-1 solve; the
    bracket it finds must be one the cvxpy probes confirm: its upper end certified, its
    lower end not certifiable."""
    sys, Fs, Dd, region = random_problem(seed)
    fast = sftc.UIODesignProblem(sys, Fs=Fs, Dd=Dd)
    assert fast._probe_backend is not None
    obs = fast.solve(region=region)
    assert obs.certificate.ok
    lo, hi = obs.certificate.gamma_bracket
    assert hi == pytest.approx(obs.gamma) and lo < hi <= lo * 1.01 * (1 + 1e-12)
    slow = sftc.UIODesignProblem(sys, Fs=Fs, Dd=Dd)
    slow._probe_backend = None  # the cvxpy probes only, as before sftc.lmi.direct
    ref = slow.solve(region=region)
    # both refined gammas are within 1 % of the smallest certifiable one
    assert obs.gamma == pytest.approx(ref.gamma, rel=0.0101)
    variant = slow._variants(region, slow.conditions(region))[0]
    fixed = SDPSpec(variant[2], 1, True, False, False, "design",
                    region=_spec_region(region))
    assert slow._certified_at(fixed, variant, region, lo, None) is None


def test_direct_probe_never_refuses_a_certifiable_gamma():
    """A gamma above a certified one is certifiable (the LMIs only get more negative).
    Where phase 1's bound on trace(P) is active its t* can be negative there (seed 4):
    the direct probe must then not decide alone."""
    for seed in range(10):
        sys, Fs, Dd, region = random_problem(seed)
        prob = sftc.UIODesignProblem(sys, Fs=Fs, Dd=Dd)
        g = prob.solve(region=region, gamma_rtol=None).gamma
        variant = prob._variants(region, prob.conditions(region))[0]
        fixed = SDPSpec(variant[2], 1, True, False, False, "design",
                        region=_spec_region(region))
        obs = prob._certified_at(fixed, variant, region, 1.05 * g, None)
        assert obs is not None and obs.certificate.ok, seed
