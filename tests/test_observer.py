import control as ct
import numpy as np
import pytest

import sftc
from conftest import PAPER_DD, TWO_SENSOR_FS, simulate_plant


@pytest.fixture
def obs(two_sensor_sys):
    return sftc.design_uio(two_sensor_sys, Fs=TWO_SENSOR_FS, Dd=PAPER_DD,
                           region=sftc.Disk(0.5, 0.45))


def _record(sys, T=300, seed=0):
    rng = np.random.default_rng(seed)
    u = rng.standard_normal((1, T))
    s = np.where(np.arange(T) > 100, 0.5, 0.0)[None, :]
    X, Y = simulate_plant(sys, TWO_SENSOR_FS, u, s, x0=[0.1, 0.0, 0.0])
    return u, s, X, Y


def test_step_equals_estimate(obs, two_sensor_sys):
    u, s, X, Y = _record(two_sensor_sys)
    res = obs.estimate(Y, u)
    obs.reset()
    steps = np.column_stack([obs.step(Y[:, k], u[:, k]) for k in range(Y.shape[1])])
    np.testing.assert_allclose(steps, res.outputs[:4], rtol=0, atol=1e-12)


def test_estimate_labels_and_shapes(obs, two_sensor_sys):
    u, s, X, Y = _record(two_sensor_sys, T=50)
    res = obs.estimate(Y, u)
    assert res.output_labels == ["xhat[0]", "xhat[1]", "xhat[2]", "shat[0]",
                                 "yhat[0]", "yhat[1]", "r[0]", "r[1]"]
    assert res.outputs.shape == (8, 50) and res.states.shape == (4, 50)
    assert res.input_labels == ["y[0]", "y[1]", "u[0]"]
    np.testing.assert_allclose(res.time, np.arange(50) * 1e-3)
    # r = y - yhat, yhat = C_bar xhat (55)
    np.testing.assert_allclose(res.outputs[6:], Y - obs.descriptor.C @ res.outputs[:4], atol=1e-13)


def test_to_iosystem_agrees_with_estimate(obs, two_sensor_sys):
    u, s, X, Y = _record(two_sensor_sys)
    res = obs.estimate(Y, u)
    io = obs.to_iosystem()
    t = res.time
    out = ct.input_output_response(io, t, np.vstack([Y, u]))
    np.testing.assert_allclose(out.outputs, res.outputs, rtol=0, atol=1e-10)


def test_to_iosystem_in_interconnect(obs, two_sensor_sys):
    """The observer wired to the plant with ct.interconnect reconstructs the fault."""
    T = 400
    t = np.arange(T) * 1e-3
    plant = ct.ss(two_sensor_sys.A, np.hstack([two_sensor_sys.B, np.zeros((3, 1))]),
                  two_sensor_sys.C, np.hstack([np.zeros((2, 1)), TWO_SENSOR_FS]), dt=1e-3,
                  inputs=["u[0]", "s"], outputs=["y[0]", "y[1]"], name="plant")
    est = obs.to_iosystem(name="uio")
    # signals connect by name: plant.y[k] -> uio.y[k], the input u[0] feeds both
    sysc = ct.interconnect([plant, est], inplist=["u[0]", "s"],
                           outlist=["uio.shat[0]", "uio.xhat[0]", "plant.y[1]"],
                           ignore_outputs=["uio.xhat[1]", "uio.xhat[2]", "uio.yhat[0]",
                                           "uio.yhat[1]", "uio.r[0]", "uio.r[1]"])
    assert sysc.noutputs == 3
    s = np.where(t > 0.1, 0.3, 0.0)
    resp = ct.input_output_response(sysc, t, np.vstack([np.sin(5 * t), s]),
                                    X0=[0.2, 0, 0, 0, 0, 0, 0])
    np.testing.assert_allclose(resp.outputs[0, -50:], 0.3, atol=1e-8)
    # the healthy sensor y[1] is the true position
    np.testing.assert_allclose(resp.outputs[1, -50:], resp.outputs[2, -50:], atol=1e-8)


def test_lipschitz_to_iosystem_agrees():
    Ts = 0.01
    sys = ct.ss([[1.0, Ts], [-2 * Ts, 1 - 0.5 * Ts]], [[0.0], [Ts]], [[1.0, 0.0], [1.0, 0.0]],
                0, dt=Ts)
    phi = lambda x, u: np.array([0.0, Ts * 0.8 * np.sin(x[0])])
    obs = sftc.design_uio(sys, Fs=[[1.0], [0.0]], lipschitz=Ts * 0.8, nonlinearity=phi,
                          region=sftc.Disk(0.5, 0.45))
    T = 200
    u = np.cos(np.arange(T) * 0.03)[None, :]
    X, Y = simulate_plant(sys, [[1.0], [0.0]], u, np.full((1, T), 0.2), [0.5, 0.0], phi=phi)
    res = obs.estimate(Y, u)
    out = ct.input_output_response(obs.to_iosystem(), res.time, np.vstack([Y, u]))
    np.testing.assert_allclose(out.outputs, res.outputs, rtol=0, atol=1e-10)
    with pytest.raises(ValueError, match="must return a vector of length 2; found shape"):
        bad = sftc.LipschitzUIO(obs.descriptor, obs.L1, obs.H, nonlinearity=lambda x, u: [1.0])
        bad.step(Y[:, 0], u[:, 0])
    with pytest.raises(TypeError, match="nonlinearity.x, u. must return a real vector of length "
                                        "2; found str"):
        bad = sftc.LipschitzUIO(obs.descriptor, obs.L1, obs.H, nonlinearity=lambda x, u: "ab")
        bad.step(Y[:, 0], u[:, 0])


def test_feedthrough_is_subtracted():
    """y = C x + D u + Fs s: the observer must use y - D u."""
    A = np.array([[0.8, 0.0], [0.1, 0.7]])  # x1 reaches the healthy sensor via x2
    B = np.array([[1.0], [0.5]])
    C = np.array([[1.0, 0.0], [0.0, 1.0]])
    D = np.array([[0.3], [-0.2]])
    sys = ct.ss(A, B, C, D, dt=0.1)
    obs = sftc.design_uio(sys, Fs=[[1.0], [0.0]], region=sftc.Disk(0.0, 0.6))
    rng = np.random.default_rng(2)
    T = 200
    u = rng.standard_normal((1, T))
    s = np.full((1, T), 0.7)
    X, Y = simulate_plant(sys, [[1.0], [0.0]], u, s, x0=[1.0, -1.0])
    res = obs.estimate(Y, u)
    np.testing.assert_allclose(res.outputs[:3, -20:], np.vstack([X, s])[:, -20:], atol=1e-9)
    np.testing.assert_allclose(res.outputs[5:7, -20:], 0, atol=1e-9)  # residual
    out = ct.input_output_response(obs.to_iosystem(), res.time, np.vstack([Y, u]))
    np.testing.assert_allclose(out.outputs, res.outputs, atol=1e-10)


def test_bad_measurements(obs):
    with pytest.raises(ValueError, match=r"y must be a vector of length 2 \(measurements\); found shape \(3,\)"):
        obs.step([1.0, 2.0, 3.0], [0.0])
    with pytest.raises(ValueError, match="y must be finite; found nan in channel 1"):
        obs.step([1.0, np.nan], [0.0])
    with pytest.raises(ValueError, match="u is required: the plant has 1 input"):
        obs.step([1.0, 1.0])
    with pytest.raises(ValueError, match="u must have length 1; found length 2"):
        obs.step([1.0, 1.0], [0.0, 1.0])
    with pytest.raises(ValueError, match=r"outputs has the wrong shape: expected 2 x any"):
        obs.estimate(np.zeros((3, 10)), np.zeros((1, 10)))
    with pytest.raises(ValueError, match=r"inputs has the wrong shape: expected 1 x 10"):
        obs.estimate(np.zeros((2, 10)), np.zeros((1, 9)))
    with pytest.raises(ValueError, match=r"outputs must be finite; found inf in channel 0 at sample 0"):
        obs.estimate(np.full((2, 10), np.inf), np.zeros((1, 10)))
    with pytest.raises(ValueError, match="initial_state must have length 4; found length 3"):
        obs.reset(np.zeros(3))
    with pytest.raises(TypeError, match=r"y must be a real vector of length 2 \(measurements\); "
                                        "found str"):
        obs.step("ab", [0.0])
    with pytest.raises(ValueError, match=r"batch_start needs xbar0 of shape \(2, 4\) and y0 of "
                                         r"shape \(2, 2\); found \(3, 4\) and \(2, 2\)"):
        obs.batch_start(2, np.zeros((3, 4)), np.zeros((2, 2)))
    with pytest.raises(TypeError, match="descriptor must be an sftc.DescriptorSystem .*found str"):
        sftc.UnknownInputObserver("aug", obs.L1, obs.H)
    with pytest.raises(TypeError, match="name must be a str or None; found int"):
        obs.to_iosystem(name=3)
    with pytest.raises(TypeError, match="name must be a str or None; found int"):
        sftc.UnknownInputObserver(obs.descriptor, obs.L1, obs.H, name=3)


def test_hold_policy(two_sensor_sys, obs):
    held = sftc.UnknownInputObserver(obs.descriptor, obs.L1, obs.H, nan_policy="hold")
    with pytest.raises(ValueError, match="needs a finite first measurement"):
        held.step([np.nan, 1.0], [0.0])
    held.reset()
    ref = sftc.UnknownInputObserver(obs.descriptor, obs.L1, obs.H)
    a1 = held.step([1.0, 2.0], [0.0])
    b1 = ref.step([1.0, 2.0], [0.0])
    a2 = held.step([np.nan, 2.5], [0.0])
    b2 = ref.step([1.0, 2.5], [0.0])  # the held value of channel 0
    np.testing.assert_array_equal(a1, b1)
    np.testing.assert_array_equal(a2, b2)
    with pytest.raises(ValueError, match="nan_policy must be one of 'raise', 'hold'"):
        sftc.UnknownInputObserver(obs.descriptor, obs.L1, obs.H, nan_policy="zero")


def test_reset_with_initial_state(obs):
    z0 = np.array([1.0, 2.0, 3.0, 4.0])
    obs.reset(z0)
    xhat = obs.step([0.0, 0.0], [0.0])
    np.testing.assert_array_equal(xhat, z0)  # xhat_0 = z_0 + H y_0 with y_0 = 0


def test_nan_policy_is_an_option_of_design_estimate_and_observer_from_gain():
    """Issue 14 finding 6: nan_policy in design_uio / observer_from_gain / estimate; plain
    integer indices in the messages."""
    sys = ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=0.1)
    obs = sftc.design_uio(sys, Fs=[[1.0], [0.0]], region=sftc.Disk(0.0, 0.5),
                          nan_policy="hold")
    assert obs.nan_policy == "hold"
    # the designed gain certifies: no CertificateWarning (an error in the test settings)
    og = sftc.observer_from_gain(sys, obs.L1, Fs=[[1.0], [0.0]], nan_policy="hold")
    assert og.certificate.ok and og.nan_policy == "hold"
    with pytest.raises(ValueError, match="nan_policy must be one of 'raise', 'hold'"):
        sftc.design_uio(sys, Fs=[[1.0], [0.0]], nan_policy="skip")
    x = 0.8 * 0.9 ** np.arange(6)
    Y = np.vstack([x + 0.2, x])
    Y[1, 3] = np.nan
    held = Y.copy()
    held[1, 3] = held[1, 2]
    U = np.zeros((1, 6))
    np.testing.assert_array_equal(obs.estimate(Y, U).outputs, obs.estimate(held, U).outputs)
    raising = sftc.design_uio(sys, Fs=[[1.0], [0.0]], region=sftc.Disk(0.0, 0.5))
    with pytest.raises(ValueError, match=r"found nan in channel 1 at sample 3; use "
                                         r"nan_policy='hold'"):
        raising.estimate(Y, U)
    np.testing.assert_array_equal(raising.estimate(Y, U, nan_policy="hold").outputs,
                                  obs.estimate(held, U).outputs)
    Y[0, 0] = np.nan
    with pytest.raises(ValueError, match="must start finite with nan_policy='hold'; found nan "
                                         "in channel 0 at sample 0"):
        obs.estimate(Y, U)
    with pytest.raises(ValueError, match=r"inputs must have finite entries; found nan at "
                                         r"index \(0, 2\)$"):
        obs.estimate(held, [[0, 0, np.nan, 0, 0, 0]])


def _loop_on_the_estimate(obs, sys, split, T=400, seed=3):
    """A loop whose control u_k = K (r_k - xhat_k) uses the estimate at k: with the split
    (correct, the control, predict) or with step after the control is known."""
    rng = np.random.default_rng(seed)
    A, B, C = (np.asarray(M, float) for M in (sys.A, sys.B, sys.C))
    Fs = np.asarray(obs.Fs)
    x = np.array([0.1, 0.0, 0.0])[:A.shape[0]]
    ref = 0.5 * np.sign(np.sin(np.arange(T) * 0.02))
    s = np.where(np.arange(T) > 150, 0.3, 0.0)
    obs.reset()
    xs, ests = [], []
    for k in range(T):
        y = C @ x + Fs[:, 0] * s[k] + 1e-3 * rng.standard_normal(C.shape[0])
        if split:
            est = obs.correct(y)
            xhat = est.xhat
        else:  # the same control from a probe copy of the estimate, then step
            xhat = (obs.z + obs.H @ y)[:obs.nplant]
        u = np.array([0.8 * (ref[k] - xhat[0])])
        if split:
            obs.predict(u)
            ests.append(np.concatenate([est.xhat, est.shat]))
        else:
            ests.append(obs.step(y, u))
        xs.append(x)
        x = A @ x + B @ u
    return np.array(xs), np.array(ests)


@pytest.mark.parametrize("backend", ["step", "lipschitz"])
def test_correct_then_predict_is_step(backend, two_sensor_sys):
    if backend == "lipschitz":
        sys = ct.ss([[1.0, 0.01], [-0.02, 0.995]], [[0.0], [0.01]], [[1.0, 0.0]] * 2, 0,
                    dt=0.01)
        phi = lambda x, u: np.array([0.0, 0.008 * np.sin(x[0])])
        obs = sftc.design_uio(sys, Fs=[[1.0], [0.0]], lipschitz=0.008, nonlinearity=phi,
                              region=sftc.Disk(0.5, 0.45))
    else:
        sys = two_sensor_sys
        obs = sftc.design_uio(sys, Fs=TWO_SENSOR_FS, Dd=PAPER_DD, region=sftc.Disk(0.5, 0.45))
    xs_split, est_split = _loop_on_the_estimate(obs, sys, split=True)
    xs_step, est_step = _loop_on_the_estimate(obs, sys, split=False)
    # same arithmetic in another order: rounding only (the compiled step may fuse it)
    scale = np.abs(est_step).max()
    np.testing.assert_allclose(est_split, est_step, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(xs_split, xs_step, rtol=0, atol=1e-12 * np.abs(xs_step).max())
    # and the loop closed on the estimate works: the fault estimate converges to 0.3
    assert abs(est_split[-1, -1] - 0.3) < 0.02


def test_correct_returns_the_residuals_and_refuses_misuse(obs):
    y = np.array([0.3, 0.1])
    obs.reset()
    xbar = obs.z + obs.H @ y
    est = obs.correct(y)
    C = np.asarray(obs.plant_C)
    np.testing.assert_allclose(est.r, y - C @ est.xhat, rtol=0, atol=1e-15)
    paper = obs.correct(y, residual="paper")
    np.testing.assert_allclose(paper.r, y - obs.descriptor.C @ xbar, rtol=0, atol=1e-15)
    np.testing.assert_allclose(np.concatenate([est.xhat, est.shat]), xbar, rtol=0, atol=0)
    obs.predict([0.0])
    with pytest.raises(RuntimeError, match=r"call correct\(y\) first"):
        obs.predict([0.0])
    obs.step(y, [0.0])  # step advances itself: nothing is pending after it
    with pytest.raises(RuntimeError, match=r"call correct\(y\) first"):
        obs.predict([0.0])
    with pytest.raises(ValueError, match="residual must be one of 'paper', 'fault'"):
        obs.correct(y, residual="both")
    with pytest.raises(ValueError, match="y must be a vector of length 2"):
        obs.correct([1.0])
    obs.correct(y)
    with pytest.raises(ValueError, match="u must have length 1; found length 2"):
        obs.predict([0.0, 1.0])
    D = ct.ss([[0.8, 0.0], [0.1, 0.7]], [[1.0], [0.5]], np.eye(2), [[0.3], [-0.2]], dt=0.1)
    with_d = sftc.design_uio(D, Fs=[[1.0], [0.0]], region=sftc.Disk(0.0, 0.6))
    with pytest.raises(ValueError, match=r"feedthrough from u \(D = 0\).*use step\(y, u\)"):
        with_d.correct([1.0, 0.0])


def test_batch_steps_are_those_of_the_matrices(obs):
    """batch_correct / batch_advance (with its cached contiguous transposes) give the
    numbers of (19) written with the matrices' transposed views, to rounding, and see a
    rebound matrix. Bitwise equality is not asserted: whether a matmul with a contiguous
    copy and one with a transposed view take the same BLAS kernel depends on numpy (equal
    under numpy 2.4, where the campaigns were compared; not under 1.24)."""
    rng = np.random.default_rng(3)
    nz, p = obs.H.shape
    C = obs.descriptor.C
    a = np.abs

    def advance(Z, y, u, L):
        want = (Z @ obs.SA.T - (Z @ C.T) @ obs.L1.T) + u @ obs.SB.T + y @ L.T
        # the rounding of every product and sum: a few eps times the sum of |terms|
        size = (a(Z) @ a(obs.SA.T) + (a(Z) @ a(C.T)) @ a(obs.L1.T) + a(u) @ a(obs.SB.T)
                + a(y) @ a(L.T))
        return want, 4 * (nz + p + obs.ncontrols) * np.finfo(float).eps * size

    for trial in range(200):
        N = int(rng.integers(1, 40))
        scale = 10.0 ** rng.uniform(-6, 3)
        Z, y = rng.normal(size=(N, nz)) * scale, rng.normal(size=(N, p))
        u = rng.normal(size=(N, obs.ncontrols))
        want, tol = advance(Z, y, u, obs.L)
        assert np.all(np.abs(obs.batch_advance(Z, Z, y, u) - want) <= tol)
        got = obs.batch_correct(Z, y)
        assert np.all(np.abs(got - (Z + y @ obs.H.T))
                      <= 4 * p * np.finfo(float).eps * (a(Z) + a(y) @ a(obs.H.T)))
    other = sftc.UnknownInputObserver(obs.descriptor, obs.L1, obs.H)
    other.batch_advance(Z, Z, y, u)  # caches its transposes
    other.L = 2.0 * obs.L
    want, tol = advance(Z, y, u, 2.0 * obs.L)
    assert np.all(np.abs(other.batch_advance(Z, Z, y, u) - want) <= tol)
