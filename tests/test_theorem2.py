"""Structured Theorem 2, the feasibility report of design_uio, and regions in designs."""

import operator
import warnings

import control as ct
import cvxpy as cp
import numpy as np
import pytest

import sftc
from sftc.lmi.certificate import equilibrated_max_eig
from sftc.lmi.theorems import Ops, lmi_45, lmi_data
from sftc.plants.flexible_joint import flexible_joint
from conftest import simulate_plant, TWO_SENSOR_FS

FS_SPEED = [[0.0], [1.0]]  # the motor-speed sensor may be faulty; the angle is healthy


@pytest.fixture(scope="module")
def arm():
    return flexible_joint(1e-3)


# ------------------------------------------------------------- structured vs unstructured
def test_structured_certifies_where_unstructured_cannot(arm):
    sys, phi, zeta, G, Hx = arm
    assert zeta == pytest.approx(3.33e-3)
    with pytest.raises(sftc.InfeasibleDesignError, match="no strictly feasible point") as exc:
        sftc.design_uio(sys, Fs=FS_SPEED, lipschitz=zeta, nonlinearity=phi)
    err = exc.value
    assert err.margin >= 0 and err.best_margin == -err.margin
    assert err.failed == ("(45)",)
    assert 1e-4 < err.largest_lipschitz < zeta
    assert "G_phi" in str(err) and "largest zeta" in str(err)

    obs = sftc.design_uio(sys, Fs=FS_SPEED, lipschitz=zeta, nonlinearity=phi,
                          G_phi=G, H_phi=Hx)
    assert isinstance(obs, sftc.LipschitzUIO) and obs.certificate.ok
    assert any("lie in range(G_phi)" in n for n in obs.certificate.notes)
    # the certificate checked the structured (45): its matrix is 5 + 1 + 5 wide
    data = lmi_data(obs.descriptor, obs.H, zeta, G, Hx)[1]
    M = lmi_45(data, obs.P, obs.P @ obs.L1, None, obs.epsilon, Ops(np.block, operator.matmul),
               with_disturbance=False)
    assert M.shape == (11, 11) and np.linalg.eigvalsh(M).max() < 0
    # sftc.certify recomputes the structured (45) from the observer; without its
    # structure the same gain fails the paper's unstructured (45)
    assert sftc.certify(obs, region=sftc.Disk(0.0, 1.0)).ok
    obs.G_phi = obs.H_phi = None
    bare = sftc.certify(obs, region=sftc.Disk(0.0, 1.0))
    assert not bare.ok and any(f.startswith("LMI (45)") for f in bare.failures)
    obs.G_phi, obs.H_phi = G, Hx

    # the observer converges on the nonlinear plant with a faulty speed sensor
    T = 4000
    k = np.arange(T)
    u = 0.5 * np.sin(2 * np.pi * 0.5 * k * 1e-3)[None, :]
    s = np.where(k > 1000, 0.3, 0.0)[None, :]
    X, Y = simulate_plant(sys, FS_SPEED, u, s, x0=[0.5, 0.0, 0.8, 0.0], phi=phi)
    e = np.vstack([X, s]) - obs.estimate(Y, u).outputs[:5]
    assert np.abs(e[:, -500:]).max() < 1e-6 * np.abs(e[:, 0]).max()


def test_identity_structure_is_the_unstructured_design():
    """G_phi = H_phi = I is the paper's unstructured (40): the structured path builds the
    same LMI data bit for bit, hence the same SDP and the same observer, and that observer
    satisfies the paper's (45) written out here from (40) (Sigma restricted to the plant,
    zeta [I 0]), not through lmi_data."""
    Ts = 0.01
    A = np.array([[1.0, Ts], [-2 * Ts, 1 - 0.5 * Ts]])
    sys = ct.ss(A, [[0.0], [Ts]], [[1.0, 0.0], [1.0, 0.0]], 0, dt=Ts)
    zeta = Ts * 0.8
    phi = lambda x, u: np.array([0.0, zeta * np.sin(x[0])])
    region = sftc.Disk(0.5, 0.45)
    plain = sftc.design_uio(sys, Fs=[[1.0], [0.0]], lipschitz=zeta, nonlinearity=phi,
                            region=region)
    eye = sftc.design_uio(sys, Fs=[[1.0], [0.0]], lipschitz=zeta, nonlinearity=phi,
                          region=region, G_phi=np.eye(2), H_phi=np.eye(2))
    aug = plain.descriptor
    d0 = lmi_data(aug, plain.H, zeta)[1]
    d1 = lmi_data(aug, plain.H, zeta, np.eye(2), np.eye(2))[1]
    np.testing.assert_array_equal(d0.Sphi, d1.Sphi)
    np.testing.assert_array_equal(d0.Zeta, d1.Zeta)
    # the same data: the same compiled problem and the same deterministic CLARABEL run
    np.testing.assert_array_equal(eye.H, plain.H)
    np.testing.assert_array_equal(eye.P, plain.P)
    np.testing.assert_array_equal(eye.L1, plain.L1)
    assert eye.epsilon == plain.epsilon
    for obs in (plain, eye):
        cert = obs.certificate
        assert cert.ok and set(cert.lmi_max_eig) == {"(45)", "(46)"}
        assert np.all(region.distance(obs.poles()) < 1)
        assert np.all(np.linalg.eigvalsh(obs.P) > 0)
    # the identity structure certified as the unstructured observer: the same numbers
    structured = sftc.certify(eye, region=region)
    eye.G_phi = eye.H_phi = None
    unstructured = sftc.certify(eye, region=region)
    assert structured.ok and unstructured.ok
    assert unstructured.lmi_max_eig_equilibrated == structured.lmi_max_eig_equilibrated
    # the paper's (45) from (40): Sigma = I - H C, F = Sigma A - L1 C, Sigma[:, :n] the
    # channel of phi, zeta^2 [I 0]^T [I 0] the S-procedure term; negative definite with the
    # certificate's margin (on the unit-diagonal equilibrated matrix)
    n, nb = 2, aug.nstates
    Sigma = np.eye(nb) - plain.H @ aug.C
    F = Sigma @ aug.A - plain.L1 @ aug.C
    P, eps = plain.P, plain.epsilon
    Zb = zeta * np.hstack([np.eye(n), np.zeros((n, nb - n))])
    S = Sigma[:, :n]
    M45 = np.block([[-P + eps * Zb.T @ Zb, np.zeros((nb, n)), F.T @ P],
                    [np.zeros((n, nb)), -eps * np.eye(n), S.T @ P],
                    [P @ F, P @ S, -P]])
    assert equilibrated_max_eig((M45 + M45.T) / 2) <= -plain.certificate.margin


def _bare_largest_zeta(sys, Fs, G, Hx, zeta_hi, steps=14):
    """Bisection on zeta with a bare cvxpy max-margin solve of (45)+(46), unit disk."""
    aug = sftc.augment(sys, Fs)
    from sftc.conditions import general_H

    H = general_H(aug)[0]
    nb, n = aug.nstates, aug.nplant
    Sigma = np.eye(nb) - H @ aug.C
    SA, C = Sigma @ aug.A, aug.C
    Sphi = Sigma[:, :n] @ G
    Hb = np.hstack([Hx, np.zeros((Hx.shape[0], nb - n))])

    def feasible(z):
        P = cp.Variable((nb, nb), symmetric=True)
        Q = cp.Variable((nb, C.shape[0]))
        eps = cp.Variable(nonneg=True)
        t = cp.Variable()
        m = Sphi.shape[1]
        FtP = SA.T @ P - C.T @ Q.T
        M45 = cp.bmat([[-P + eps * z ** 2 * Hb.T @ Hb, np.zeros((nb, m)), FtP],
                       [np.zeros((m, nb)), -eps * np.eye(m), Sphi.T @ P],
                       [FtP.T, P @ Sphi, -P]])
        PF = P @ SA - Q @ C
        M46 = cp.bmat([[-P, PF], [PF.T, -P]])
        cons = [(M45 + M45.T) / 2 << -t * np.eye(2 * nb + m),
                (M46 + M46.T) / 2 << -t * np.eye(2 * nb), P >> t * np.eye(nb),
                cp.trace(P) == nb]
        prob = cp.Problem(cp.Maximize(t), cons)
        with warnings.catch_warnings():
            # cvxpy's note on an optimal_inaccurate status, which counts as infeasible here
            warnings.filterwarnings("ignore", message="Solution may be inaccurate",
                                    category=UserWarning)
            prob.solve(solver="CLARABEL", max_iter=500)
        return prob.status == "optimal" and t.value > 1e-7

    lo, hi = 0.0, zeta_hi
    for _ in range(steps):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if feasible(mid) else (lo, mid)
    return lo


def test_largest_lipschitz_agrees_with_bare_cvxpy(arm):
    sys, phi, zeta, G, Hx = arm
    with pytest.raises(sftc.InfeasibleDesignError) as exc:
        sftc.design_uio(sys, Fs=FS_SPEED, lipschitz=zeta, nonlinearity=phi)
    got = exc.value.largest_lipschitz
    bare = _bare_largest_zeta(sys, FS_SPEED, np.eye(4), np.eye(4), zeta)
    assert got == pytest.approx(bare, rel=0.10)
    # and a design slightly below it certifies
    obs = sftc.design_uio(sys, Fs=FS_SPEED, lipschitz=0.9 * got, nonlinearity=phi)
    assert obs.certificate.ok


def test_structured_largest_lipschitz_brackets_the_certifiable_zeta(arm):
    # A bare cvxpy solve in the original coordinates loses this problem from zeta ~ 0.5
    # (its P needs a condition number above 1e8 there; sftc's scaled coordinates do not),
    # so the oracle here is the design itself. Near the boundary (zeta ~ 330-400) the
    # margins fall below the solver's precision (~1e-7): the bracket is about +-15 %.
    sys, phi, _, G, Hx = arm
    kw = dict(Fs=FS_SPEED, nonlinearity=phi, G_phi=G, H_phi=Hx)
    with pytest.raises(sftc.InfeasibleDesignError) as exc:
        sftc.design_uio(sys, lipschitz=500.0, **kw)
    got = exc.value.largest_lipschitz
    assert 100 < got < 500
    assert sftc.design_uio(sys, lipschitz=0.9 * got, **kw).certificate.ok
    with pytest.raises(sftc.InfeasibleDesignError) as exc:
        sftc.design_uio(sys, lipschitz=1.4 * got, **kw)
    assert exc.value.margin >= 0


# ------------------------------------------------- margins on a set known by construction
def _embedded(a):
    """x1+ = a x1 + phi1(x1) (seen by no sensor), x2+ = 0.5 x2 (seen by both sensors)."""
    sys = ct.ss(np.diag([a, 0.5]), [[0.0], [1.0]], [[0.0, 1.0], [0.0, 1.0]], 0, dt=1.0)
    return sys, np.array([[1.0], [0.0]]), np.array([[1.0, 0.0]])


@pytest.mark.parametrize("a, zeta", [(0.5, 0.45), (0.5, 0.55), (-0.7, 0.2), (-0.7, 0.35),
                                     (0.9, 0.15)])
def test_margin_nonnegative_exactly_when_infeasible(a, zeta):
    # a quadratic Lyapunov function exists exactly when |a| + zeta < 1 (small gain)
    sys, G, Hx = _embedded(a)
    phi = lambda x, u: np.array([zeta * np.sin(x[0]), 0.0])
    feasible = abs(a) + zeta < 1
    kw = dict(Fs=[[1.0], [0.0]], lipschitz=zeta, nonlinearity=phi, G_phi=G, H_phi=Hx)
    if feasible:
        assert sftc.design_uio(sys, **kw).certificate.ok
    else:
        with pytest.raises(sftc.InfeasibleDesignError) as exc:
            sftc.design_uio(sys, **kw)
        err = exc.value
        assert err.margin >= 0 and err.failed == ("(45)",)
        assert err.largest_lipschitz == pytest.approx(1 - abs(a), rel=0.02)


def test_theorem_1_report():
    # Theorem 1 with a disturbance and a fixed gamma below the optimum: (31) fails
    A = [[1, 0.001, 0], [0, 0.9998, 0.0005], [0, -0.2911, 0.2311]]
    sys = ct.ss(A, [[0.02], [0], [0]], [[1, 0, 0], [1, 0, 0]], 0, dt=1e-3)
    region = sftc.Disk(0.5, 0.45)
    best = sftc.design_uio(sys, Fs=TWO_SENSOR_FS, Dd=[[0], [0], [1]], region=region)
    with pytest.raises(sftc.InfeasibleDesignError) as exc:
        sftc.design_uio(sys, Fs=TWO_SENSOR_FS, Dd=[[0], [0], [1]], region=region,
                        gamma=best.gamma * 0.5)
    err = exc.value
    assert err.margin >= 0 and err.largest_lipschitz is None and "(31)" in err.failed


def test_certificate_failure_after_solver_point_is_reported_as_such(arm):
    # one iteration: the solver's point is not a solution, though the LMIs are feasible
    sys, phi, zeta, G, Hx = arm
    with pytest.raises(sftc.InfeasibleDesignError,
                       match="failed the a-posteriori certificate") as exc:
        sftc.design_uio(sys, Fs=FS_SPEED, lipschitz=zeta, nonlinearity=phi, G_phi=G,
                        H_phi=Hx, max_iters=1)
    err = exc.value
    assert err.margin < 0 and err.failed and err.largest_lipschitz is None
    assert "strictly feasible points" in str(err) and err.status in str(err)


# --------------------------------------------------------------------- structure checks
def test_phi_outside_range_of_G_is_said(arm):
    sys, phi, zeta, G, Hx = arm
    wrong_G = np.array([[0.0], [0.0], [1.0], [0.0]])  # phi enters row 4, not 3
    with pytest.warns(sftc.CertificateWarning, match="do NOT lie in range"):
        obs = sftc.design_uio(sys, Fs=FS_SPEED, lipschitz=zeta, nonlinearity=phi,
                              G_phi=wrong_G, H_phi=Hx)
    assert any("do NOT lie" in n for n in obs.certificate.notes)


@pytest.mark.parametrize("kwargs, exc, match", [
    (dict(G_phi=np.ones((3, 1))), ValueError, "G_phi has the wrong shape: expected 4 x any"),
    (dict(H_phi=np.ones((1, 5))), ValueError, "H_phi has the wrong shape: expected any x 4"),
    (dict(G_phi="e4"), TypeError, "G_phi must be a real matrix"),
    (dict(lipschitz=-1e-3), ValueError, "lipschitz must be a finite non-negative number"),
    (dict(lipschitz=None, nonlinearity=None, G_phi=np.ones((4, 1))), ValueError,
     "G_phi was given without lipschitz"),
    (dict(lipschitz=None, nonlinearity=None, H_phi=np.ones((1, 4))), ValueError,
     "H_phi was given without lipschitz"),
])
def test_bad_structure(arm, kwargs, exc, match):
    sys, phi, zeta, G, Hx = arm
    args = dict(Fs=FS_SPEED, lipschitz=zeta, nonlinearity=phi)
    args.update(kwargs)
    with pytest.raises(exc, match=match):
        sftc.UIODesignProblem(sys, **args)


# ----------------------------------------------------------------------- regions in designs
@pytest.mark.parametrize("region", [
    sftc.HalfPlane(0.6),
    sftc.Ellipse(0.4, 0.35, 0.1),
    sftc.Disk(0.5, 0.45) & sftc.HalfPlane(0.6) & sftc.HalfPlane(0.2, "right"),
], ids=repr)
def test_regions_certified_every_pole_in_every_member(two_sensor_sys, region):
    obs = sftc.design_uio(two_sensor_sys, Fs=TWO_SENSOR_FS, region=region)
    cert = obs.certificate
    assert cert.ok
    used = cert.region
    for m in used.members:
        assert np.all(m.contains(obs.poles())), m
    assert cert.pole_distance < 1
    assert len([k for k in cert.lmi_max_eig if k.startswith("(32)")]) == len(used.members)


def test_disk_path_unchanged_by_regions(two_sensor_sys):
    # a Disk keeps its parameterised compiled problem (no region in the cache key)
    prob = sftc.UIODesignProblem(two_sensor_sys, Fs=TWO_SENSOR_FS)
    for r in (0.45, 0.4):
        prob.solve(region=sftc.Disk(0.5, r))
    assert all(len(k) == 6 for k in prob.backend._cache)
    prob.solve(region=sftc.Disk(0.5, 0.45) & sftc.HalfPlane(0.6))
    assert any(len(k) == 7 for k in prob.backend._cache)


def test_observer_from_gain_refuses_other_regions(two_sensor_sys):
    obs = sftc.design_uio(two_sensor_sys, Fs=TWO_SENSOR_FS, region=sftc.Disk(0.5, 0.45))
    with pytest.raises(TypeError, match="observer_from_gain certifies a Disk region"):
        sftc.observer_from_gain(two_sensor_sys, obs.L1, Fs=TWO_SENSOR_FS,
                                region=sftc.HalfPlane(0.6))


# ----------------------------------------------------------- the MMP section of reproduce
def test_reproduce_writes_the_theorem2_section(tmp_path, monkeypatch):
    # the analysis itself steps the physical model for minutes (run by `sftc reproduce`);
    # here its plumbing into the report and the JSON, with the case study stubbed
    import json

    from sftc.casestudy import configurations, reproduce, theorem2 as casestudy_theorem2
    from sftc.cli import build_parser

    canned = {"lipschitz": {"x": {"value": 8e-4, "x": [2.3, 89.0, 80.0], "u": [-6.0]},
                            "v": {"value": 1.8}, "F_net": {"value": 33.7},
                            "all": {"value": 33.7}},
              "largest_certifiable": {"unstructured": 0.075, "G_phi = e_F": 0.42},
              "best_structure": "G_phi = e_F", "region": "Disk(center=0.5, radius=0.45)",
              "envelope": {"lower": [-1.8, -157.0, -1127.0], "upper": [2.3, 89.0, 427.0],
                           "u": [-6.1, 6.5]},
              "verdict": {"certified": False, "measured_zeta": 33.7, "largest_zeta": 0.42,
                          "ratio": 80.2, "dominant_row": "F_net"},
              "local": {"value": 3.3, "fraction": 0.05, "certified_unstructured": False}}
    seen = {}

    def analysis(signals):
        seen["signals"] = signals
        return canned

    fake = {"dual-sensor": {"config": {"notes": [], "certified": True, "certificate": {}},
                            "cases": [], "signals": "SIGNALS"}}
    monkeypatch.setattr(casestudy_theorem2, "theorem2_analysis", analysis)
    monkeypatch.setattr(configurations, "run_case_study", lambda *a, **k: fake)
    monkeypatch.setattr(reproduce, "tables", lambda results: "")
    js = tmp_path / "r.json"
    args = build_parser().parse_args(["reproduce", "--quick", "--configs", "dual-sensor",
                                      "--out", str(tmp_path), "--json", str(js)])
    assert reproduce.main(args) == 0
    assert seen["signals"] == "SIGNALS"  # the case study's own runs give the envelope
    assert json.loads(js.read_text())["theorem2"]["verdict"]["ratio"] == 80.2
    report = (tmp_path / "report.md").read_text()
    assert "## Theorem 2 on the MMP" in report and "NOT certifiable" in report
    assert "G_phi = e_F (largest zeta 0.42), falls short by a factor 80.2" in report
    args = build_parser().parse_args(["reproduce", "--quick", "--no-theorem2", "--configs",
                                      "dual-sensor", "--out", str(tmp_path)])
    seen.clear()
    assert reproduce.main(args) == 0 and not seen
