"""Operating points: linearize, and observers and banks that take absolute signals."""

import control as ct
import numpy as np
import pytest

import sftc
from sftc.operating_point import OperatingPoint
from sftc.simulate import NonlinearPlant, simulate_closed_loop

DT = 0.1


def tank(sensors=2, dt=0):
    """A tank whose outflow goes with the square root of its level; u: inflow."""
    kw = dict(states=["h"], inputs=["u[0]"], outputs=[f"y[{k}]" for k in range(sensors)])
    if dt:
        upd = lambda t, x, u, p: [x[0] + dt * (u[0] - np.sqrt(max(x[0], 0.0)))]
        return ct.nlsys(upd, lambda t, x, u, p: [x[0]] * sensors, dt=dt, name="tank", **kw)
    return ct.nlsys(lambda t, x, u, p: [u[0] - np.sqrt(max(x[0], 0.0))],
                    lambda t, x, u, p: [x[0]] * sensors, name="tank", **kw)


def test_linearize_matches_the_analytic_zoh_model():
    h0 = 2.0
    sys, op = sftc.linearize(tank(), [h0], [np.sqrt(h0)], dt=DT)
    a = -1.0 / (2.0 * np.sqrt(h0))  # d/dh (u - sqrt(h))
    # python-control's Jacobian is a forward difference of step 1e-6: its error in a is
    # 1e-6 |f''| / 2 = 4e-8 (f'' = h^-1.5 / 4), 1.2e-7 of a; A = exp(a dt) moves by
    # dt |a| 1.2e-7 relative, B by about 1.2e-7: tolerances 1e-8 and 5e-7
    np.testing.assert_allclose(sys.A, [[np.exp(a * DT)]], rtol=1e-8)
    np.testing.assert_allclose(sys.B, [[(np.exp(a * DT) - 1.0) / a]], rtol=5e-7)
    # C = dh/dh by the same difference quotient: exact but for its rounding, 2e-16 / 1e-6
    np.testing.assert_allclose(sys.C, [[1.0], [1.0]], rtol=0, atol=1e-9)
    assert sys.dt == DT and sys.input_labels == ["u[0]"] and sys.state_labels == ["h"]
    np.testing.assert_allclose(op.x, [h0])
    np.testing.assert_allclose(op.u, [np.sqrt(h0)])
    np.testing.assert_allclose(op.y, [h0, h0])
    # a discrete-time plant is linearised as it is
    dsys, dop = sftc.linearize(tank(dt=DT), [h0], [np.sqrt(h0)])
    np.testing.assert_allclose(dsys.A, [[1.0 + DT * a]], rtol=1e-7)  # dt 4e-8 / 0.96
    assert dsys.dt == DT


def test_linearize_refuses_and_warns():
    with pytest.warns(UserWarning, match="not an equilibrium"):
        sftc.linearize(tank(), [2.0], [0.0], dt=DT)
    with pytest.raises(ValueError, match="continuous-time: give dt"):
        sftc.linearize(tank(), [2.0], [np.sqrt(2.0)])
    with pytest.raises(ValueError, match="dt must be None or the same"):
        sftc.linearize(tank(dt=DT), [2.0], [np.sqrt(2.0)], dt=0.2)
    with pytest.raises(ValueError, match="dt must be a positive sampling time"):
        sftc.linearize(tank(), [2.0], [np.sqrt(2.0)], dt=-1.0)
    with pytest.raises(ValueError, match="x_op must be finite"):
        sftc.linearize(tank(), [np.nan], [1.0], dt=DT)
    with pytest.raises(ValueError, match="x_op must have length 1; found length 2"):
        sftc.linearize(tank(), [1.0, 2.0], [1.0], dt=DT)
    with pytest.raises(TypeError, match="plant must be a control.NonlinearIOSystem"):
        sftc.linearize("tank", [1.0], [1.0], dt=DT)


@pytest.fixture(scope="module")
def lin():
    sys, op = sftc.linearize(tank(), [2.0], [np.sqrt(2.0)], dt=DT)
    return sys, op


def _record(T=200, seed=0):
    """The nonlinear discrete tank (Euler at DT/20) near its operating point, absolute
    levels, a fault of 0.1 on sensor 0 from sample 80."""
    rng = np.random.default_rng(seed)
    u = np.sqrt(2.0) + 0.05 * rng.standard_normal(T)
    h = np.empty(T)
    x = 2.0
    for k in range(T):
        h[k] = x
        for _ in range(20):
            x += DT / 20 * (u[k] - np.sqrt(x))
    y = np.vstack([h + 0.1 * (np.arange(T) >= 80), h])
    return y, u[None]


def test_observer_with_an_operating_point_takes_absolute_signals(lin):
    sys, op = lin
    region = sftc.Disk(0.3, 0.25)
    dev = sftc.design_uio(sys, Fs=[[1.0], [0.0]], region=region)
    ab = sftc.design_uio(sys, Fs=[[1.0], [0.0]], region=region, operating_point=op)
    assert ab.operating_point is op and dev.operating_point is None
    y, u = _record()
    want = dev.estimate(y - op.y[:, None], u - op.u[:, None]).outputs
    got = ab.estimate(y, u).outputs
    # [xhat, shat, yhat, r]: the state and the output estimate shifted by the point, the
    # fault estimate and the residual the same (the same arithmetic on the same numbers)
    shift = np.concatenate([op.x, [0.0], op.y, [0.0, 0.0]])[:, None]
    np.testing.assert_allclose(got, want + shift, rtol=0, atol=1e-12)
    # the fault estimate is the absolute fault of 0.1 (the model is a linearisation)
    assert abs(got[1, -1] - 0.1) < 5e-3
    # step, correct/predict, batch and the I/O system agree with estimate
    ab.reset()
    steps = np.column_stack([ab.step(y[:, k], u[:, k]) for k in range(y.shape[1])])
    np.testing.assert_allclose(steps, got[:2], rtol=0, atol=1e-12)
    ab.reset()
    split = []
    for k in range(y.shape[1]):
        est = ab.correct(y[:, k])
        ab.predict(u[:, k])
        split.append(np.concatenate([est.xhat, est.shat]))
    np.testing.assert_allclose(np.array(split).T, got[:2], rtol=0, atol=1e-12)
    Z = ab.batch_start(1, got[None, :2, 0], y[None, :, 0])
    for k in range(3):
        xb = ab.batch_correct(Z, y[None, :, k])
        np.testing.assert_allclose(xb[0], got[:2, k], rtol=0, atol=1e-12)
        Z = ab.batch_advance(Z, xb, y[None, :, k], u[None, :, k])
    resp = ct.input_output_response(ab.to_iosystem(), np.arange(y.shape[1]) * DT,
                                    np.vstack([y, u]))
    np.testing.assert_allclose(resp.outputs, got, rtol=0, atol=1e-10)


def test_lipschitz_observer_with_an_operating_point(lin):
    sys, op = lin
    phi = lambda x, u: np.array([0.001 * np.sin(x[0])])
    kw = dict(Fs=[[1.0], [0.0]], region=sftc.Disk(0.3, 0.25), lipschitz=0.001,
              nonlinearity=phi)
    dev = sftc.design_uio(sys, **kw)
    ab = sftc.design_uio(sys, operating_point=op, **kw)
    y, u = _record(T=60)
    want = dev.estimate(y - op.y[:, None], u - op.u[:, None]).outputs
    shift = np.concatenate([op.x, [0.0], op.y, [0.0, 0.0]])[:, None]
    np.testing.assert_allclose(ab.estimate(y, u).outputs, want + shift, rtol=0, atol=1e-12)
    resp = ct.input_output_response(ab.to_iosystem(), np.arange(60) * DT, np.vstack([y, u]))
    np.testing.assert_allclose(resp.outputs, want + shift, rtol=0, atol=1e-10)


def test_bank_with_an_operating_point(lin):
    sys3, op3 = sftc.linearize(tank(sensors=3), [2.0], [np.sqrt(2.0)], dt=DT)
    region = sftc.Disk(0.3, 0.25)
    dev = sftc.design_uio_bank(sys3, region=region)
    ab = sftc.design_uio_bank(sys3, region=region, operating_point=op3)
    y2, u = _record()
    y = np.vstack([y2, y2[1]])
    R = 1e-4
    a = ab.isolate(y, u, noise_cov=R, false_alarm=1e-3)
    d = dev.isolate(y - op3.y[:, None], u - op3.u[:, None], noise_cov=R, false_alarm=1e-3)
    np.testing.assert_array_equal(a.isolated, d.isolated)
    np.testing.assert_allclose(a.statistics, d.statistics, rtol=0, atol=1e-9)
    ab.configure(R, 1e-3)
    ab.reset([2.0])
    assert abs(ab.correct(y[:, 0]).xhat[0] - 2.0) < 1e-12  # starts from the given level
    # the real-time split on absolute signals decides what isolate decides
    ab.reset()
    g = np.empty_like(a.statistics)
    for k in range(y.shape[1]):
        est = ab.correct(y[:, k])
        g[:, k] = est.g
        assert est.isolated == a.isolated[k]
        ab.predict(u[:, k])
    np.testing.assert_allclose(g, a.statistics, rtol=1e-9, atol=1e-9)
    with pytest.raises(ValueError, match=r"operating_point.y must have length 3 \(as the "
                                         r"bank's model\); found length 2"):
        sftc.design_uio_bank(sys3, region=region, operating_point=lin[1])


def test_simulator_runs_absolute_observers_on_the_nonlinear_plant(lin):
    sys, op = lin
    region = sftc.Disk(0.3, 0.25)
    ab = sftc.design_uio(sys, Fs=[[1.0], [0.0]], region=region, operating_point=op)
    dev = sftc.design_uio(sys, Fs=[[1.0], [0.0]], region=region)
    plant = tank(dt=DT)
    T = 300
    t = np.arange(T) * DT
    kw = dict(timepts=t, reference=2.0 + 0.2 * (t > 5), fault=0.3 * (t > 15),
              threshold=0.05, initial_state=[2.0])
    pid = dict(Kp=1.0, Ki=0.3, Kd=0.0)
    # the observer converts (absolute plant, absolute observer) ...
    a = simulate_closed_loop(plant, ab, pid, **kw)
    # ... or the plant does (NonlinearPlant with the point, deviation observer)
    d = simulate_closed_loop(NonlinearPlant(plant, operating_point=op), dev, pid, **kw)
    np.testing.assert_allclose(a.position, d.position, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.xhat, d.xhat + op.x[None, :, None], rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.shat, d.shat, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(a.alarm, d.alarm)
    # and the fault is compensated: the level tracks its reference, not the faulty reading
    assert a.alarm[0, 200:].all()
    assert abs(a.position[0, -1] - 2.2) < 0.02


def test_operating_point_checks():
    with pytest.raises(ValueError, match="operating_point.x must be finite"):
        OperatingPoint(x=[np.inf], u=[0.0], y=[0.0])
    sys = ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=0.1)
    op = OperatingPoint(x=[1.0, 2.0], u=[0.0], y=[1.0, 1.0])
    with pytest.raises(ValueError, match=r"operating_point.x must have length 1 \(as the "
                                         r"observer's model\); found length 2"):
        sftc.design_uio(sys, Fs=[[1.0], [0.0]], region=sftc.Disk(0.0, 0.5),
                        operating_point=op)
    with pytest.raises(TypeError, match="operating_point must be an sftc.OperatingPoint"):
        sftc.design_uio(sys, Fs=[[1.0], [0.0]], region=sftc.Disk(0.0, 0.5),
                        operating_point={"x": [1.0]})
    assert "OperatingPoint(x=[1.0, 2.0]" in repr(op)
