"""The Kalman baselines on a user's plant: tuning inputs asked for (no case-study units),
``to_iosystem``, and the nonlinearity called once per batch where it takes 2-D arrays."""

import control as ct
import numpy as np
import pytest

pytest.importorskip("filterpy")

from sftc.baselines import (DEFAULT_FAULT_RATE, DEFAULT_RESOLUTION, FaultEKF,  # noqa: E402
                            FaultUKF, kalman_tuning)
from sftc.baselines._nonlinear import Nonlinearity, numeric_jacobian  # noqa: E402

FS = np.array([[1.0], [0.0]])


@pytest.fixture
def plant():
    """A user's plant in its own units: two states, two sensors, dt = 0.05 s."""
    A = [[0.95, 0.04], [-0.1, 0.9]]
    return ct.ss(A, [[0.0], [0.05]], [[1.0, 0.0], [1.0, 0.2]], 0, dt=0.05)


def phi(x, u):
    """Elementwise in the columns of x: accepts x (n,) and x (n, M) alike."""
    return np.array([0.02 * np.sin(x[1]), 0.05 * np.tanh(x[0]) * u[0]])


def phi_norm(x, u):
    """np.linalg.norm(x) of a 2-D x is the norm of the whole matrix: not vectorisable."""
    return 0.01 * np.linalg.norm(x) * np.ones(2)


# ------------------------------------------------------------------ tuning inputs
@pytest.mark.parametrize("make", [kalman_tuning, FaultEKF, FaultUKF])
def test_fault_rate_is_asked_for(plant, make):
    with pytest.raises(ValueError, match="fault_rate is required: the expected rate of "
                                         "change of a sensor fault in units of y per "
                                         "second.*found None"):
        make(plant, FS, noise_std=0.01)


@pytest.mark.parametrize("make", [kalman_tuning, FaultEKF])
def test_resolution_is_asked_for_only_without_noise(plant, make):
    with pytest.raises(ValueError, match="resolution is required when noise_std = 0.*"
                                         "found noise_std=0, resolution=None"):
        make(plant, FS, fault_rate=2.0)
    with pytest.raises(ValueError, match="resolution must be a finite positive"):
        make(plant, FS, fault_rate=2.0, resolution=-1.0)


def test_without_resolution_R_is_the_noise_alone(plant):
    # the rule with delta = 0: R = sigma^2 I, the floor eps_x = 1e-6 sigma^2, Q_s = (rho dt)^2
    sv, rho = 0.01, 2.0
    tun = kalman_tuning(plant, FS, noise_std=sv, fault_rate=rho)
    np.testing.assert_array_equal(tun.R, sv ** 2 * np.eye(2))
    C = np.asarray(plant.C)
    Cp = np.linalg.pinv(C)
    Qx = sv ** 2 * Cp @ Cp.T + 1e-6 * sv ** 2 * np.eye(2)
    np.testing.assert_allclose(tun.Q[:2, :2], 0.5 * (Qx + Qx.T), rtol=1e-14, atol=0)
    assert tun.Q[2, 2] == (rho * 0.05) ** 2 and tun.rule["resolution"] is None
    assert np.all(np.linalg.eigvalsh(tun.Q) > 0)


def test_the_case_study_values_give_the_former_rule_bitwise(plant):
    # the former defaults (7.5, 1e-3), now passed explicitly, give the former formula to
    # the last bit: R = (sigma^2 + delta^2 / 12) I, floor 1e-6 delta^2 / 12
    sv, drms = 0.002, 0.0026
    Dd = np.array([[0.0], [1.0]])
    tun = kalman_tuning(plant, FS, Dd, noise_std=sv, disturbance_rms=drms,
                        fault_rate=DEFAULT_FAULT_RATE, resolution=DEFAULT_RESOLUTION)
    r = sv ** 2 + DEFAULT_RESOLUTION ** 2 / 12.0
    Cp = np.linalg.pinv(np.asarray(plant.C))
    Qx = drms ** 2 * (Dd @ Dd.T) + 1.0 * r * (Cp @ Cp.T) + 1e-6 * (
        DEFAULT_RESOLUTION ** 2 / 12.0) * np.eye(2)
    np.testing.assert_array_equal(tun.R, r * np.eye(2))
    np.testing.assert_array_equal(tun.Q[:2, :2], 0.5 * (Qx + Qx.T))
    assert tun.Q[2, 2] == (DEFAULT_FAULT_RATE * 0.05) ** 2


@pytest.mark.parametrize("name", ["ekf", "ukf", "ekf-nl"])
def test_campaign_estimators_pass_the_case_study_values(name):
    from sftc.campaign import Campaign, configuration, make_estimator

    campaign = Campaign()
    cfg = configuration("dual-sensor")
    est = make_estimator(name, cfg, campaign)
    assert est.tuning.rule["fault_rate"] == campaign.fault_rate == DEFAULT_FAULT_RATE
    assert est.tuning.rule["resolution"] == DEFAULT_RESOLUTION


# ------------------------------------------------------------------ to_iosystem
def step_loop(est, Y, U, x0):
    """The estimates of step(), and the filter's prior mean before each step."""
    est.reset(x0)
    out, priors = [], []
    for y, u in zip(Y, U):
        priors.append(np.ravel(est.filter.x).copy())
        out.append(est.step(y, u))
    return np.array(out), np.array(priors)


@pytest.mark.parametrize("cls", [FaultEKF, FaultUKF])
@pytest.mark.parametrize("nonlinear", [False, True])
def test_iosystem_response_equals_the_step_loop(plant, cls, nonlinear):
    rng = np.random.default_rng(0)
    T = 120
    Y = rng.normal(size=(T, 2)) + np.where(np.arange(T) >= 60, 0.4, 0.0)[:, None] * FS.T
    U = rng.normal(size=(T, 1))
    x0 = np.array([0.2, -0.1, 0.0])
    est = cls(plant, FS, noise_std=0.05, fault_rate=1.0,
              nonlinearity=phi if nonlinear else None)
    io = est.to_iosystem()
    assert isinstance(io, ct.NonlinearIOSystem)
    resp = ct.input_output_response(io, np.arange(T) * 0.05, np.hstack([Y, U]).T,
                                    est.iosystem_state(x0))
    ref, priors = step_loop(est, Y, U, x0)
    # the same filterpy operations on the same numbers: equal up to rounding; 1e-12
    # relative to the size of the signals leaves room for nothing else
    scale = np.max(np.abs(ref))
    out = resp.outputs
    np.testing.assert_allclose(out[:3].T, ref, rtol=0, atol=1e-12 * scale)
    Cbar = est.Cbar
    np.testing.assert_allclose(out[3:5].T, ref @ Cbar.T, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(out[5:7].T, Y - ref @ Cbar.T, rtol=0, atol=1e-12 * scale)
    # the state at k is the filter's prior mean (and covariance) before step k
    np.testing.assert_allclose(resp.states[:est.nstates].T, priors, rtol=0,
                               atol=1e-12 * scale)


def test_iosystem_signals_are_the_uios(plant):
    import sftc

    uio = sftc.design_uio(plant, Fs=FS, region=sftc.Disk(0.0, 0.9))
    ekf = FaultEKF.from_observer(uio, noise_std=0.05, fault_rate=1.0)
    a, b = ekf.to_iosystem(), uio.to_iosystem()
    assert a.input_labels == b.input_labels and a.output_labels == b.output_labels
    assert a.name == "ekf" and ekf.to_iosystem(name="kf").name == "kf"
    ukf = FaultUKF(plant, FS, noise_std=0.05, fault_rate=1.0)
    io = ukf.to_iosystem()
    nb = 3
    assert io.nstates == nb + nb * nb + (2 * nb + 1) * nb
    assert io.state_labels[:4] == ["xbar[0]", "xbar[1]", "xbar[2]", "P[0,0]"]
    assert io.state_labels[-1] == f"sigma[{2 * nb},{nb - 1}]"
    np.testing.assert_array_equal(ukf.iosystem_state()[nb:nb + nb * nb], ukf.P0.ravel())


def test_iosystem_fault_residual_and_refusals(plant):
    ekf = FaultEKF(plant, FS, noise_std=0.05, fault_rate=1.0)
    io = ekf.to_iosystem(residual="fault")
    y, u = np.array([0.3, -0.2]), np.array([0.1])
    X0 = ekf.iosystem_state()
    out = io.output(0.0, X0, np.r_[y, u])
    ekf.reset()
    xhat = ekf.step(y, u)
    np.testing.assert_allclose(out[5:], y - np.asarray(plant.C) @ xhat[:2], rtol=0,
                               atol=1e-15)
    with pytest.raises(ValueError, match="residual must be one of 'paper', 'fault'"):
        ekf.to_iosystem(residual="both")
    with pytest.raises(TypeError, match="name must be a str or None; found int"):
        ekf.to_iosystem(name=3)
    with pytest.raises(ValueError, match="initial_state must have length 3; found length 2"):
        ekf.iosystem_state([0.0, 0.0])


def test_iosystem_in_a_loop_connected_by_name_equals_simulate_closed_loop():
    # the blocks of sftc.ftc_interconnect, the EKF's I/O system in the UIO's place,
    # against the vectorised simulator with filterpy's objects (the same operations)
    import sftc
    from sftc.detection import SensorFaultCompensator
    from sftc.interconnect import with_sensor_faults

    P = ct.c2d(ct.ss([[0, 1], [0, -10]], [[0], [20]], [[1, 0], [1, 0]], 0), 1e-3)
    ekf = FaultEKF(P, FS, noise_std=0.002, fault_rate=2.0, engine="filterpy")
    gains = dict(Kp=20.0, Ki=5.0, Kd=0.5)
    blocks = [with_sensor_faults(P, FS, name="plant"),
              ekf.to_iosystem(name="uio", residual="fault"),
              SensorFaultCompensator(FS, np.asarray(P.C), threshold=0.02,
                                     residual="fault").to_iosystem("compensator", dt=1e-3),
              sftc.PID(dt=1e-3, **gains).to_iosystem("pid", feedback=0)]
    loop = ct.interconnect(blocks, inputs=["y_r", "s[0]"],
                           outputs=["ytrue[0]", "ytrue[1]", "yc[0]", "yc[1]", "shat[0]",
                                    "r[0]", "r[1]", "alarm"],
                           ignore_outputs=["uio.yhat[0]", "uio.yhat[1]"])
    X0 = np.concatenate([np.zeros(blocks[0].nstates), ekf.iosystem_state(),
                         np.zeros(sum(b.nstates for b in blocks[2:]))])
    t = np.arange(800) * 1e-3
    s = np.where(t >= 0.3, 0.2, 0.0)
    ref = 1.0 + 0.5 * np.sin(4 * t)
    resp = ct.input_output_response(loop, t, [ref, s], X0)
    sig = sftc.simulate_closed_loop(P, ekf, gains, timepts=t, reference=ref, fault=s,
                                    threshold=0.02, Fs=FS)
    out = dict(zip(loop.output_labels, resp.outputs))
    # rounding only: python-control sums the interconnection in another order
    np.testing.assert_allclose(out["ytrue[0]"], sig.position[0], rtol=0, atol=1e-9)
    np.testing.assert_allclose(out["shat[0]"], sig.shat[0, 0], rtol=0, atol=1e-9)
    np.testing.assert_array_equal(out["alarm"] > 0.5, sig.alarm[0])
    assert sig.alarm[0, t >= 0.35].all() and abs(sig.shat[0, 0, -1] - 0.2) < 0.01


# ------------------------------------------------------------------ vectorised phi
class Counting:
    def __init__(self, fcn):
        self.fcn, self.calls = fcn, 0

    def __call__(self, x, u):
        self.calls += 1
        return self.fcn(x, u)


def run_batch(est, N=8, T=30, seed=1):
    rng = np.random.default_rng(seed)
    st = est.batch_start(N, 0.1 * rng.normal(size=(N, est.nstates)), None)
    out = []
    for _ in range(T):
        xh = est.batch_correct(st, rng.normal(size=(N, 2)))
        out.append(xh)
        st = est.batch_advance(st, xh, None, rng.normal(size=(N, 1)))
    return np.array(out)


@pytest.mark.parametrize("cls", [FaultEKF, FaultUKF])
def test_a_vectorisable_nonlinearity_is_called_once_per_batch(plant, cls):
    counted = Counting(phi)
    kw = dict(noise_std=0.05, fault_rate=1.0)
    est = cls(plant, FS, nonlinearity=counted, **kw)
    assert est.vectorized is None
    got = run_batch(est, T=1)  # the first batch decides: loop and batch both called
    assert est.vectorized is True
    counted.calls = 0
    got = run_batch(est, T=30)
    # per step: the transition, plus (EKF) the 2 n perturbed states of the Jacobian
    per_step = 2 if cls is FaultEKF else 1
    assert counted.calls == 30 * per_step
    looped = Counting(phi)
    ref = run_batch(cls(plant, FS, nonlinearity=looped, vectorized=False, **kw), T=30)
    assert looped.calls == 30 * 8 * (1 + 2 * 2 if cls is FaultEKF else 2 * 3 + 1)
    # np.sin, np.tanh of an array against the same of its entries: a few ulps at most,
    # which the filter's updates carry along; 1e-12 relative is rounding, not a model error
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-14)


def test_a_nonlinearity_that_is_not_vectorisable_is_looped(plant):
    est = FaultEKF(plant, FS, nonlinearity=phi_norm, noise_std=0.05, fault_rate=1.0)
    got = run_batch(est)
    assert est.vectorized is False
    ref = run_batch(FaultEKF(plant, FS, nonlinearity=phi_norm, vectorized=False,
                             noise_std=0.05, fault_rate=1.0))
    np.testing.assert_array_equal(got, ref)  # the same per-run calls, the same numbers
    bad = FaultEKF(plant, FS, nonlinearity=phi_norm, vectorized=True, noise_std=0.05,
                   fault_rate=1.0)
    with pytest.raises(ValueError, match=r"vectorized=True: nonlinearity\(x \(n, M\), u "
                                         r"\(m, M\)\) must return shape \(2, 8\); found "
                                         r"\(2,\)"):
        run_batch(bad)
    with pytest.raises(ValueError, match="vectorized must be None, True or False; found "
                                         "'yes'"):
        FaultUKF(plant, FS, vectorized="yes", noise_std=0.05, fault_rate=1.0)


def test_batched_central_differences_equal_the_per_state_ones():
    rng = np.random.default_rng(2)
    X, U = rng.normal(size=(5, 2)), rng.normal(size=(5, 1))
    for vec in (False, None):
        nl = Nonlinearity(phi, 2, vectorized=vec)
        J = nl.jacobian_rows(X, U)
        ref = np.array([numeric_jacobian(nl, X[i], U[i]) for i in range(5)])
        if vec is False:  # the same calls in the same order: bitwise
            np.testing.assert_array_equal(J, ref)
        else:  # a few ulps of phi, divided by the step 2e-6: below 1e-9 absolute
            np.testing.assert_allclose(J, ref, rtol=0, atol=1e-9)
        exact = np.array([[[0.0, 0.02 * np.cos(x[1])],
                           [0.05 * u[0] / np.cosh(x[0]) ** 2, 0.0]] for x, u in zip(X, U)])
        np.testing.assert_allclose(J, exact, rtol=0, atol=1e-9)  # h^2 f''' ~ 1e-13
    bad = Nonlinearity(lambda x, u: np.full(np.shape(x), np.inf if np.ndim(x) == 2 else 0.0),
                       2, vectorized=True)
    with pytest.raises(ValueError, match="returned non-finite values"):
        bad.rows(X, U)
