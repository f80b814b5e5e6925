"""EKF / UKF baselines: oracles (hand-written Kalman filters), convergence, errors."""

import pickle
import sys

import control as ct
import numpy as np
import pytest

pytest.importorskip("filterpy")

from sftc.baselines import (DEFAULT_FAULT_RATE, DEFAULT_RESOLUTION, FaultEKF,  # noqa: E402
                            FaultUKF, kalman_tuning)
from sftc.exceptions import BackendUnavailableError  # noqa: E402

from conftest import PAPER_A, PAPER_B, TWO_SENSOR_FS  # noqa: E402

#: the tuning inputs the filters of these tests used as defaults before the rule asked for
#: them: the case study's fault rate (mm/s) and resolution (mm)
CASE_STUDY = dict(fault_rate=DEFAULT_FAULT_RATE, resolution=DEFAULT_RESOLUTION)


def random_model(seed=0, n=3, p=2):
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, n))
    A *= 0.95 / max(abs(np.linalg.eigvals(A)))
    return ct.ss(A, rng.normal(size=(n, 1)), rng.normal(size=(p, n)), 0, dt=0.01)


def kalman_oracle(Abar, Bbar, Cbar, Q, R, P0, x0, Y, U, phi=None, jac=None, n=None):
    """Textbook (E)KF: update with y_k (Joseph form), then predict with u_k."""
    x, P = np.array(x0, float), np.array(P0, float)
    out = []
    I = np.eye(len(x))
    for y, u in zip(Y, U):
        S = Cbar @ P @ Cbar.T + R
        K = P @ Cbar.T @ np.linalg.inv(S)
        x = x + K @ (y - Cbar @ x)
        P = (I - K @ Cbar) @ P @ (I - K @ Cbar).T + K @ R @ K.T
        out.append(x.copy())
        F = Abar.copy()
        xn = Abar @ x + Bbar @ u
        if phi is not None:
            xn[:n] += phi(x[:n], u)
            F[:n, :n] += jac(x[:n], u)
        x, P = xn, F @ P @ F.T + Q
    return np.array(out)


def run_single(est, Y, U, x0):
    est.reset(x0)
    return np.array([est.step(y, u) for y, u in zip(Y, U)])


@pytest.fixture
def data():
    rng = np.random.default_rng(1)
    T = 200
    return rng.normal(size=(T, 2)), rng.normal(size=(T, 1)), rng.normal(size=4)


@pytest.mark.parametrize("cls, tol", [(FaultEKF, 1e-10), (FaultUKF, 1e-8)])
def test_linear_filter_equals_hand_written_kalman_filter(cls, tol, data):
    Y, U, x0 = data
    sys_ = random_model()
    est = cls(sys_, [[1.0], [0.0]], noise_std=0.1, fault_rate=3.0, resolution=DEFAULT_RESOLUTION)
    ref = kalman_oracle(est.Abar, est.Bbar, est.Cbar, est.Q, est.R, est.P0, x0, Y, U)
    got = run_single(est, Y, U, x0)
    np.testing.assert_allclose(got, ref, rtol=tol, atol=tol)
    # the augmented model is diag(A, I), [B; 0], [C, Fs]
    np.testing.assert_array_equal(est.Abar[:3, :3], sys_.A)
    assert est.Abar[3, 3] == 1.0 and np.all(est.Cbar[:, 3] == [1.0, 0.0])


@pytest.mark.parametrize("engine, tol", [("filterpy", 1e-12), ("batched", 1e-9)])
@pytest.mark.parametrize("cls", [FaultEKF, FaultUKF])
def test_batch_interface_equals_single_runs(cls, engine, tol, data):
    # filterpy's objects in lock-step: the single runs' very numbers; sftc's batched
    # equations: the same to rounding (1e-9, tests/test_batched_kalman.py)
    Y, U, x0 = data
    est = cls(random_model(), [[1.0], [0.0]], noise_std=0.1, engine=engine, **CASE_STUDY)
    X0 = np.vstack([x0, 2 * x0])
    Ys = np.stack([Y, -Y], axis=1)  # (T, N, p)
    state = est.batch_start(2, X0, Ys[0])
    got = []
    for k in range(len(Y)):
        xhat = est.batch_correct(state, Ys[k])
        got.append(xhat)
        state = est.batch_advance(state, xhat, Ys[k], np.stack([U[k], U[k]]))
    got = np.array(got)
    np.testing.assert_allclose(got[:, 0], run_single(est, Y, U, x0), rtol=tol, atol=tol)
    np.testing.assert_allclose(got[:, 1], run_single(est, -Y, U, 2 * x0), rtol=tol,
                               atol=tol)


def test_nonlinear_ekf_equals_hand_written_ekf(data):
    Y, U, _ = data
    sys_ = ct.ss([[0.9]], [[0.1]], [[1.0], [1.0]], 0, dt=0.01)

    def phi(x, u):
        return 0.05 * np.sin(x)

    def jac(x, u):
        return np.array([[0.05 * np.cos(x[0])]])

    x0 = np.array([0.3, 0.0])
    for analytic in (True, False):  # central differences match the analytic Jacobian
        ekf = FaultEKF(sys_, [[1.0], [0.0]], nonlinearity=phi,
                       jacobian=jac if analytic else None, noise_std=0.2, **CASE_STUDY)
        ref = kalman_oracle(ekf.Abar, ekf.Bbar, ekf.Cbar, ekf.Q, ekf.R, ekf.P0, x0,
                            0.1 * Y, U, phi=phi, jac=jac, n=1)
        np.testing.assert_allclose(run_single(ekf, 0.1 * Y, U, x0), ref,
                                   rtol=1e-7 if not analytic else 1e-10, atol=1e-9)


def test_nonlinear_ukf_tracks_the_ekf(data):
    Y, U, _ = data
    sys_ = ct.ss([[0.9]], [[0.1]], [[1.0], [1.0]], 0, dt=0.01)
    kw = dict(nonlinearity=lambda x, u: 0.05 * np.sin(x), noise_std=0.2)
    e = run_single(FaultEKF(sys_, [[1.0], [0.0]], **kw, **CASE_STUDY), 0.1 * Y, U, [0.3, 0.0])
    u = run_single(FaultUKF(sys_, [[1.0], [0.0]], **kw, **CASE_STUDY), 0.1 * Y, U, [0.3, 0.0])
    assert np.max(np.abs(e - u)) < 1e-3  # weak nonlinearity: nearly the same estimate


def test_tuning_rule_values():
    sys_ = ct.ss(PAPER_A, PAPER_B, np.array([[1.0, 0, 0], [1.0, 0, 0]]), 0, dt=1e-3)
    Dd = np.array([[0.0], [0.0], [2.0]])
    tun = kalman_tuning(sys_, TWO_SENSOR_FS, Dd, noise_std=0.01, disturbance_rms=0.5,
                        fault_rate=4.0, resolution=1e-3)
    r = 0.01 ** 2 + 1e-6 / 12
    np.testing.assert_allclose(tun.R, r * np.eye(2))
    eps = 1e-6 * 1e-6 / 12
    # model error on the measured state: r pinv(C) pinv(C)^T = diag(r / 2, 0, 0)
    np.testing.assert_allclose(np.diag(tun.Q),
                               [eps + r / 2, eps, eps + 0.25 * 4.0, (4e-3) ** 2])
    assert tun.Q[2, 3] == 0 and tun.Q[0, 2] == 0
    exact = kalman_tuning(sys_, TWO_SENSOR_FS, Dd, noise_std=0.01, model_error=0.0, **CASE_STUDY)
    assert exact.Q[0, 0] == pytest.approx(eps, rel=1e-9)
    np.testing.assert_allclose(tun.P0[3, 3], 2 * (4e-3) ** 2)
    np.testing.assert_allclose(tun.P0[:3, :3], tun.Q[:3, :3])
    assert np.all(np.linalg.eigvalsh(tun.Q) > 0) and np.all(np.linalg.eigvalsh(tun.P0) > 0)


def bias_run(cls, T=1500, noise=0.002):
    """Open-loop run of the dual-sensor model; bias 0.5 on sensor 0 from k = 300."""
    from sftc.casestudy import dual_sensor_model

    sys_, Dd = dual_sensor_model()
    rng = np.random.default_rng(3)
    A, B, C = (np.asarray(m) for m in (sys_.A, sys_.B, sys_.C))
    x = np.zeros(3)
    est = cls(sys_, TWO_SENSOR_FS, Dd, noise_std=noise, **CASE_STUDY)
    est.reset(np.zeros(4))
    s = np.where(np.arange(T) >= 300, 0.5, 0.0)
    shat = []
    for k in range(T):
        u = np.array([0.02 * np.sin(2 * np.pi * k / 1000)])
        y = C @ x + TWO_SENSOR_FS[:, 0] * s[k] + noise * rng.standard_normal(2)
        shat.append(est.step(y, u)[3])
        x = A @ x + B @ u
    return np.array(shat), s


@pytest.mark.parametrize("cls", [FaultEKF, FaultUKF])
def test_bias_fault_estimate_converges_on_dual_sensor_model(cls):
    shat, s = bias_run(cls)
    assert np.max(np.abs(shat[:300])) < 0.02  # no fault: estimate near zero
    late = shat[500:]
    assert abs(np.mean(late) - 0.5) < 0.005  # converged, unbiased
    assert np.std(late) < 0.005  # and filtered: below the 0.002 * sqrt(2) noise of y0 - y1


def test_closed_loop_ekf_compensates_a_bias(two_sensor_sys):
    from sftc.pid import PAPER_GAINS
    from sftc.simulate import LinearPlant, simulate_closed_loop

    plant = LinearPlant(two_sensor_sys)
    ekf = FaultEKF(two_sensor_sys, TWO_SENSOR_FS, noise_std=0.001, **CASE_STUDY)
    t = np.arange(2000) * 1e-3
    s = np.where(t >= 0.5, 0.5, 0.0)
    kw = dict(timepts=t, reference=np.full(t.size, 1.5), fault=s, Fs=TWO_SENSOR_FS,
              initial_state=[1.5, 0, 0])
    on = simulate_closed_loop(plant, ekf, PAPER_GAINS, threshold=0.05, **kw)
    off = simulate_closed_loop(plant, None, PAPER_GAINS, **kw)
    assert on.alarm[0, 510:].all() and not on.alarm[0, :500].any()
    assert np.max(np.abs(on.position[0] - 1.5)) < 0.01
    assert np.max(np.abs(off.position[0] - 1.5)) > 0.3
    np.testing.assert_allclose(on.shat[0, 0, -1], 0.5, atol=1e-3)


def test_from_observer_uses_the_observers_model(two_sensor_sys):
    import sftc

    obs = sftc.design_uio(two_sensor_sys, Fs=TWO_SENSOR_FS, region=sftc.Disk(0.5, 0.45))
    ekf = FaultEKF.from_observer(obs, Dd=[[0.0], [0.0], [1.0]], disturbance_rms=0.1, **CASE_STUDY)
    np.testing.assert_array_equal(ekf.A, two_sensor_sys.A)
    np.testing.assert_array_equal(ekf.Fs, TWO_SENSOR_FS)
    assert ekf.Q[2, 2] > 0.009  # the given Dd is used when the observer has none
    assert ekf.plant_C.shape == (2, 3) and ekf.dt == 1e-3
    with pytest.raises(TypeError, match="descriptor"):
        FaultEKF.from_observer(object(), **CASE_STUDY)


@pytest.mark.parametrize("cls", [FaultEKF, FaultUKF])
def test_pickle_round_trip(cls, data):
    Y, U, x0 = data
    est = cls(random_model(), [[1.0], [0.0]], **CASE_STUDY)
    clone = pickle.loads(pickle.dumps(est))
    np.testing.assert_array_equal(run_single(clone, Y[:20], U[:20], x0),
                                  run_single(est, Y[:20], U[:20], x0))
    assert "linear model" in repr(clone)


def test_bad_input_raises_clear_errors(two_sensor_sys):
    with pytest.raises(ValueError, match="Fs has the wrong shape: expected 2 x any"):
        FaultEKF(two_sensor_sys, [[1.0], [0.0], [0.0]], **CASE_STUDY)
    with pytest.raises(ValueError, match="discrete time"):
        FaultEKF(ct.ss([[-1.0]], [[1.0]], [[1.0]], 0), [[1.0]], **CASE_STUDY)
    with pytest.raises(ValueError, match="D = 0"):
        FaultEKF(ct.ss([[0.5]], [[1.0]], [[1.0]], [[1.0]], dt=1), [[1.0]], **CASE_STUDY)
    with pytest.raises(TypeError, match="control.StateSpace"):
        FaultEKF("sys", [[1.0]], **CASE_STUDY)
    with pytest.raises(TypeError, match="nonlinearity must be callable"):
        FaultEKF(two_sensor_sys, TWO_SENSOR_FS, nonlinearity=3, **CASE_STUDY)
    with pytest.raises(ValueError, match="give nonlinearity too"):
        FaultEKF(two_sensor_sys, TWO_SENSOR_FS, jacobian=lambda x, u: x, **CASE_STUDY)
    with pytest.raises(ValueError, match="fault_rate must be a finite positive"):
        FaultEKF(two_sensor_sys, TWO_SENSOR_FS, fault_rate=0.0, resolution=DEFAULT_RESOLUTION)
    with pytest.raises(ValueError, match="noise_std must be a finite non-negative"):
        FaultUKF(two_sensor_sys, TWO_SENSOR_FS, noise_std=-1.0, **CASE_STUDY)
    with pytest.raises(ValueError, match="Q has the wrong shape"):
        FaultEKF(two_sensor_sys, TWO_SENSOR_FS, Q=np.eye(3), **CASE_STUDY)
    ekf = FaultEKF(two_sensor_sys, TWO_SENSOR_FS, **CASE_STUDY)
    with pytest.raises(ValueError, match=r"xbar0 must have shape \(2, 4\)"):
        ekf.batch_start(2, np.zeros((2, 3)), None)
    with pytest.raises(ValueError, match="y must be a finite vector of length 2"):
        ekf.step([1.0, np.nan])
    bad = FaultEKF(two_sensor_sys, TWO_SENSOR_FS, nonlinearity=lambda x, u: np.zeros(2),
                   **CASE_STUDY)
    with pytest.raises(ValueError, match="length 3; found shape"):
        bad.step([0.0, 0.0], [0.0])


@pytest.mark.parametrize("kw, exc, match", [
    # given covariances were taken as they came: R = -I or 0, Q or P0 < 0 or asymmetric
    ({"R": -np.eye(2)}, ValueError, "R must be positive definite; found smallest "
                                    "eigenvalue -1"),
    ({"R": np.zeros((2, 2))}, ValueError, "R must be positive definite"),
    ({"Q": -np.eye(4)}, ValueError, "Q must be positive semidefinite"),
    ({"P0": np.diag([1.0, 1.0, 1.0, -1.0])}, ValueError, "P0 must be positive semidefinite"),
    ({"Q": np.triu(np.ones((4, 4)))}, ValueError, "Q must be symmetric"),
    ({"name": 5}, TypeError, "name must be a str or None; found int"),
    ({"kappa": "x"}, TypeError, "kappa must be a real number; found str"),
    # alpha^2 (n + kappa) <= 0: the sigma-point weights divided by zero
    ({"kappa": -4.0}, ValueError, "alpha and kappa must make the sigma-point spread"),
])
def test_bad_tuning_is_refused(two_sensor_sys, kw, exc, match):
    cls = FaultUKF if "kappa" in kw else FaultEKF
    with pytest.raises(exc, match=match):
        cls(two_sensor_sys, TWO_SENSOR_FS, **kw, **CASE_STUDY)


def test_bad_single_run_and_batch_inputs_are_refused(two_sensor_sys):
    ekf = FaultEKF(two_sensor_sys, TWO_SENSOR_FS, **CASE_STUDY)
    with pytest.raises(TypeError, match="y must be a vector of numbers; found str"):
        ekf.step("ab")
    with pytest.raises(TypeError, match="u must be a vector of numbers; found str"):
        ekf.step([1.0, 1.0], "a")
    with pytest.raises(ValueError, match="u must be finite"):  # was a NaN filter state
        ekf.step([1.0, 1.0], [np.nan])
    with pytest.raises(ValueError, match="initial_state must have length 4; found length 1"):
        ekf.reset([1.0])
    with pytest.raises(ValueError, match="initial_state must be finite"):
        ekf.reset([np.nan] * 4)
    with pytest.raises(ValueError, match="xbar0 must have finite entries"):
        ekf.batch_start(2, np.full((2, 4), np.nan), None)
    with pytest.raises(ValueError, match="N must be the number of runs, an int >= 1; "
                                         "found 'a'"):
        ekf.batch_start("a", np.zeros((2, 4)), None)
    st = ekf.batch_start(2, np.zeros((2, 4)), None)
    # a (2, 3) measurement for 2 outputs was silently cut to its first columns
    with pytest.raises(ValueError, match=r"y must have shape \(2, 2\) \(runs, outputs\); "
                                         r"found \(2, 3\)"):
        ekf.batch_correct(st, np.zeros((2, 3)))
    with pytest.raises(ValueError, match=r"u must have shape \(2, 1\)"):
        ekf.batch_advance(st, None, None, np.zeros((3, 1)))
    # a bad Dd was ignored when the observer's descriptor has its own
    import sftc

    obs = sftc.design_uio(ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=0.1),
                          Fs=[[1.0], [0.0]], Dd=[[1.0]], region=sftc.Disk(0.0, 0.5))
    with pytest.raises(TypeError, match="Dd must be a real matrix .* found str"):
        FaultEKF.from_observer(obs, Dd="x", **CASE_STUDY)
    # the tuning rule alone accepted more faults than outputs
    with pytest.raises(ValueError, match="Fs must have at most p = 2 columns"):
        kalman_tuning(two_sensor_sys, np.eye(2, 3), **CASE_STUDY)
    from sftc.baselines import MMPFilterModel, batched
    from sftc.casestudy import MMPPlant

    with pytest.raises(ValueError, match="fd_step must be a positive finite number; "
                                         "found 'x'"):
        MMPFilterModel(MMPPlant(nsensors=2, model="reduced"), fd_step="x")
    with pytest.raises(ValueError, match="n must be a state dimension"):
        batched.merwe_weights(0, 1.0, 2.0, 0.0)
    with pytest.raises(ValueError, match="alpha must be a finite real number; found nan"):
        batched.merwe_weights(3, np.nan, 2.0, 0.0)


def test_missing_filterpy_names_the_extra(monkeypatch, two_sensor_sys):
    monkeypatch.setitem(sys.modules, "filterpy", None)
    monkeypatch.setitem(sys.modules, "filterpy.kalman", None)
    with pytest.raises(BackendUnavailableError, match=r"sftc\[ekf\]"):
        FaultEKF(two_sensor_sys, TWO_SENSOR_FS, **CASE_STUDY)
    with pytest.raises(ImportError, match="filterpy"):
        FaultUKF(two_sensor_sys, TWO_SENSOR_FS, **CASE_STUDY)


# ------------------------------------------------------------- physical-plant filters
@pytest.fixture(scope="module")
def mmp_model():
    from sftc.baselines import MMPFilterModel
    from sftc.casestudy import MMPPlant

    return MMPFilterModel(MMPPlant(nsensors=2, model="reduced"))


def central(model, z, u, h):
    """Central-difference Jacobian of the model's transition with step h (test rule)."""
    J = np.empty((4, 4))
    for j in range(4):
        e = np.zeros(4)
        e[j] = h
        F = model.transition(np.array([z + e, z - e]), np.array([[u], [u]]))
        J[:, j] = (F[0] - F[1]) / (2 * h)
    return J


@pytest.mark.parametrize("z", [[0.0, 0.0, 0.0, 0.0], [0.5, 2.0, 0.05, -0.02],
                               [-1.0, -5.0, 0.3, 0.1], [0.2, 20.0, 0.5, 0.2]])
@pytest.mark.parametrize("rule", ["tangent", "central"])
def test_mmp_jacobian_rule_against_fourth_order_richardson(mmp_model, z, rule):
    # (4 D(h/2) - D(h)) / 3 cancels the h^2 error of central differences D(h): a
    # fourth-order rule; the model's Jacobian (the tangent of the stepper's sub-steps,
    # or central differences with the step 1e-4) must agree with it to 1e-5 per column
    from sftc.baselines import MMPFilterModel

    z = np.array(z)
    model = mmp_model if rule == "tangent" else MMPFilterModel(mmp_model.plant,
                                                               jacobian="central")
    assert model.jacobian_rule == rule
    J = model.jacobian(z[None], np.zeros((1, 1)))[0]
    ref = (4 * central(mmp_model, z, 0.0, 5e-4) - central(mmp_model, z, 0.0, 1e-3)) / 3
    err = np.max(np.abs(J - ref), axis=0) / np.max(np.abs(ref), axis=0)
    assert np.all(err < 1e-5), err
    # sensitivities of one 1-ms sample: dx/dx ~ 1; dx/dv below Ts (the speed decays)
    assert J[0, 0] == pytest.approx(1.0, abs=1e-3) and 0 < J[0, 1] < 1e-3


def test_mmp_model_jacobian_options(mmp_model):
    from sftc.baselines import MMPFilterModel

    with pytest.raises(ValueError, match="jacobian must be one of 'tangent', 'central'; "
                                         "found 'forward'"):
        MMPFilterModel(mmp_model.plant, jacobian="forward")

    class NoTangent:  # a plant with the stepper but without its tangent
        def __init__(self, plant):
            self._p = plant

        def __getattr__(self, name):
            if name == "step_and_jacobian":
                raise AttributeError(name)
            return getattr(self._p, name)

    with pytest.raises(TypeError, match="needs the plant's step_and_jacobian"):
        MMPFilterModel(NoTangent(mmp_model.plant))
    # a plant that is not an MMPPlant cannot be copied with other sub-steps: its own
    # step (here mmp_model's stepper, one sub-step) or an error naming the way out
    with pytest.raises(TypeError, match="substeps=1 needs an sftc.plants.mmp.MMPPlant.*"
                                        "found NoTangent.*substeps=None"):
        MMPFilterModel(NoTangent(mmp_model.plant), jacobian="central")
    central = MMPFilterModel(NoTangent(mmp_model.plant), jacobian="central", substeps=None)
    # the transition is the same whatever the rule; the Jacobians agree closely
    z, u = np.array([[0.5, 2.0, 0.05, -0.02]]), np.array([[0.1]])
    z1, J = mmp_model.transition_and_jacobian(z, u)
    z1c, Jc = central.transition_and_jacobian(z, u)
    np.testing.assert_array_equal(z1, z1c)
    np.testing.assert_array_equal(z1, mmp_model.transition(z, u))
    assert np.max(np.abs(J - Jc)) < 1e-4 * np.max(np.abs(Jc))
    assert "jacobian='tangent'" in repr(mmp_model)


def test_mmp_model_coordinates_and_disturbance_input(mmp_model):
    plant = mmp_model.plant
    X = plant.initial_state()[None] + np.array([[2e-4, 1e-3, 5e4, -2e4]])
    z = mmp_model.model_state(X)
    np.testing.assert_allclose(z, [[0.2, 1.0, 0.05, -0.02]], rtol=1e-9)
    np.testing.assert_allclose(mmp_model.physical_state(z), X, rtol=1e-12)
    # y - y_op = C z exactly: the measurement model has no offset
    np.testing.assert_allclose(plant.output(X) - plant.y_op, z @ mmp_model.C.T, atol=1e-12)
    # transition = the plant's stepper at u + u_op, zero disturbance
    u = np.array([[0.4]])
    np.testing.assert_allclose(mmp_model.transition(z, u), mmp_model.model_state(
        plant.step(X, u[:, 0] + plant.u_op, np.zeros(1))), rtol=1e-12, atol=1e-12)
    # a load (d > 0 opposes extension) decelerates the piston
    assert mmp_model.Dd[1, 0] < 0 and mmp_model.Dd.shape == (4, 1)


def test_mmp_model_steps_with_its_own_substeps():
    from sftc.baselines import MMPFilterModel
    from sftc.baselines.physical import FILTER_SUBSTEPS
    from sftc.casestudy import MMPPlant

    plant = MMPPlant(nsensors=2, model="reduced")
    model = MMPFilterModel(plant)
    # a copy of the plant with one sub-step per sample; the simulated plant untouched
    assert FILTER_SUBSTEPS == 1 and model.plant.substeps == 1 and plant.substeps == 4
    assert model.plant is not plant and "substeps=1" in repr(model)
    own = MMPFilterModel(plant, substeps=None)
    assert own.plant is plant
    fine = MMPFilterModel(plant, substeps=16)
    z = np.array([[0.0, 0.0, 0.0, 0.0], [0.5, 2.0, 0.05, -0.02], [-1.0, -5.0, 0.3, 0.1],
                  [0.2, 20.0, 0.5, 0.2]])
    u = np.array([[0.0], [0.1], [-0.2], [0.3]])
    X = own.physical_state(z)
    # substeps=None is bitwise the simulation's step
    np.testing.assert_array_equal(own.transition(z, u), own.model_state(
        plant.step(X, u[:, 0] + plant.u_op, np.zeros(4))))
    # one sub-step is a coarser discretisation of the same equations: its error against
    # 16 sub-steps is larger than that of 2 sub-steps in every state, and a small
    # part of the filter's process noise
    e1 = np.abs(model.transition(z, u) - fine.transition(z, u)).max(axis=0)
    e2 = np.abs(MMPFilterModel(plant, substeps=2).transition(z, u)
                - fine.transition(z, u)).max(axis=0)
    assert np.all(e1 > 1.5 * e2), e1 / e2
    # along a closed-loop run (bias fault, compensated), against the process noise of
    # the tuning rule with the campaigns' noise and disturbance levels
    from sftc.pid import PAPER_GAINS
    from sftc.simulate import simulate_closed_loop

    ekf = FaultEKF.from_plant(plant, TWO_SENSOR_FS, noise_std=0.002,
                              disturbance_rms=0.0045 / np.sqrt(3.0), **CASE_STUDY)
    assert ekf.model.plant.substeps == 1
    t = np.arange(800) * 1e-3
    sig = simulate_closed_loop(plant, ekf, PAPER_GAINS, timepts=t,
                               reference=np.full(t.size, 1.5), fault=0.3 * (t >= 0.2),
                               Fs=TWO_SENSOR_FS, threshold=0.05,
                               initial_state=plant.initial_state())
    Z = own.model_state(sig.states[0].T)
    U = sig.control[0][:, None] - plant.u_op
    # (the loop's input convention: the plant's own model repeats the run exactly)
    np.testing.assert_allclose(own.transition(Z[:-1], U[:-1]), Z[1:], rtol=0, atol=1e-9)
    err = model.transition(Z[:-1], U[:-1]) - fine.transition(Z[:-1], U[:-1])
    rms = np.sqrt(np.mean(err ** 2, axis=0))
    q = np.sqrt(np.diag(ekf.Q))[:4]
    assert np.all(rms > 0) and np.all(rms < 0.25 * q), rms / q
    assert FaultEKF.from_plant(plant, TWO_SENSOR_FS, substeps=None,
                               **CASE_STUDY).model.plant is plant
    with pytest.raises(ValueError, match="substeps must be None .* found 0"):
        MMPFilterModel(plant, substeps=0)
    with pytest.raises(ValueError, match="substeps must be None .* found 1.5"):
        FaultUKF.from_plant(plant, TWO_SENSOR_FS, substeps=1.5, **CASE_STUDY)


def test_mmp_model_steps_a_failed_run_again_with_more_substeps():
    # a state a diverging EKF reached in a stress campaign (paper-mismatch, gain fault,
    # 9.1 kN load): 2349 MPa in the head side; one SDIRK2 step per sample does not
    # converge there, even with the stepper's ten halvings; two sub-steps do
    from sftc.baselines import MMPFilterModel
    from sftc.baselines.physical import _SCALE_RATIO, MAX_REFINE
    from sftc.casestudy import MMPPlant

    plant = MMPPlant(nsensors=1, model="paper", substeps=8)
    model = MMPFilterModel(plant)
    bad = [0.06742858224278939, -0.429088005641589, 2349470893.220133, -1032218.4770924038]
    X = np.array([bad, plant.initial_state()])
    w, d = np.array([-113.02800126864442, 0.3]), np.zeros(2)
    with pytest.raises(FloatingPointError, match="did not converge"):
        model.plant.step(X[:1], w[:1], d[:1])
    two = MMPFilterModel(plant, substeps=2).plant
    z = model.model_state(X)
    u = (w - model.u_op)[:, None]
    # the failed run: the 2-sub-step step; the other: bitwise its 1-sub-step step
    expect = np.vstack([two.step(X[:1], w[:1], d[:1]), model.plant.step(X[1:], w[1:], d[1:])])
    np.testing.assert_array_equal(model.transition(z, u), model.model_state(expect))
    # the EKF's call: the failed run's state and Jacobian from the 2-sub-step stepper
    z1, J = model.transition_and_jacobian(z, u)
    np.testing.assert_array_equal(z1, model.transition(z, u))
    _, Jx = two.step_and_jacobian(X[:1], w[:1], d[:1])
    np.testing.assert_array_equal(J[0], Jx[0] * _SCALE_RATIO)
    # the plant itself (substeps=None) raises, as the simulation would
    with pytest.raises(FloatingPointError):
        MMPFilterModel(plant.__class__(nsensors=1, model="paper", substeps=1),
                       substeps=None).transition(z, u)
    assert MAX_REFINE == 8


def test_from_plant_on_a_linear_plant_is_the_linear_filter(two_sensor_sys):
    from sftc.simulate import LinearPlant

    Dd = np.array([[0.0], [0.0], [1.0]])
    ekf = FaultEKF.from_plant(LinearPlant(two_sensor_sys, Dd=Dd), TWO_SENSOR_FS,
                              disturbance_rms=0.1, **CASE_STUDY)
    ref = FaultEKF(two_sensor_sys, TWO_SENSOR_FS, Dd, disturbance_rms=0.1, **CASE_STUDY)
    assert ekf.model is None and ekf.model_state is None
    np.testing.assert_array_equal(ekf.Abar, ref.Abar)
    np.testing.assert_array_equal(ekf.Q, ref.Q)


@pytest.mark.parametrize("cls", [FaultEKF, FaultUKF])
def test_physical_plant_filter_in_the_closed_loop_compensates_a_bias(cls):
    from sftc.casestudy import MMPPlant
    from sftc.pid import PAPER_GAINS
    from sftc.simulate import simulate_closed_loop

    plant = MMPPlant(nsensors=2, model="reduced")
    est = cls.from_plant(plant, TWO_SENSOR_FS, noise_std=0.002, **CASE_STUDY)
    assert est.model_state is not None and est.nstates == 5
    t = np.arange(600) * 1e-3
    rng = np.random.default_rng(4)
    sig = simulate_closed_loop(plant, est, PAPER_GAINS, timepts=t,
                               reference=np.full(t.size, 1.5), fault=0.3 * (t >= 0.2),
                               Fs=TWO_SENSOR_FS, noise=0.002 * rng.standard_normal((1, 2, 600)),
                               threshold=0.05, initial_state=plant.initial_state())
    shat = sig.shat[0, 0]
    assert np.max(np.abs(shat[:200])) < 0.02  # started at the true state: no transient
    assert abs(np.mean(shat[300:]) - 0.3) < 0.005
    assert sig.alarm[0, 250:].all() and not sig.alarm[0, :200].any()
    assert np.max(np.abs(sig.position[0, 300:] - 1.5)) < 0.02  # compensated


def test_engine_and_model_errors(two_sensor_sys, mmp_model):
    with pytest.raises(ValueError, match="engine must be one of 'batched', 'filterpy'"):
        FaultEKF(two_sensor_sys, TWO_SENSOR_FS, engine="numba", **CASE_STUDY)
    sys4 = ct.ss(np.eye(4), np.zeros((4, 1)), mmp_model.C, 0, dt=1e-3)
    with pytest.raises(ValueError, match="either nonlinearity"):
        FaultEKF(sys4, TWO_SENSOR_FS, model=mmp_model, nonlinearity=lambda x, u: x, **CASE_STUDY)
    with pytest.raises(TypeError, match="model must have a callable 'transition'"):
        FaultEKF(sys4, TWO_SENSOR_FS, model=object(), **CASE_STUDY)
    with pytest.raises(ValueError, match="model must have nstates = 3"):
        FaultEKF(two_sensor_sys, TWO_SENSOR_FS, model=mmp_model, **CASE_STUDY)
    from sftc.baselines import MMPFilterModel

    with pytest.raises(TypeError, match="physical MMP plant"):
        MMPFilterModel(object())
    with pytest.raises(ValueError, match="fd_step must be a positive"):
        MMPFilterModel(mmp_model.plant, fd_step=0.0)
