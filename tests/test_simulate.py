import warnings

import control as ct
import numpy as np
import pytest

import sftc
from sftc.pid import PAPER_GAINS
from sftc.simulate import LinearPlant, simulate_closed_loop
from conftest import PAPER_A, PAPER_B, PAPER_C, PAPER_DD, TWO_SENSOR_FS


@pytest.fixture
def dual():
    sys = ct.ss(PAPER_A, PAPER_B, np.vstack([PAPER_C, PAPER_C]), 0, dt=1e-3)
    obs = sftc.design_uio(sys, Fs=TWO_SENSOR_FS, Dd=PAPER_DD, region=sftc.Disk(0.5, 0.45))
    return sys, obs


def test_linear_plant_rejects_feedthrough_from_the_pid_input():
    with pytest.raises(ValueError, match=r"D = 0 from its controlled input u\[0\]"):
        LinearPlant(ct.ss([[0.5]], [[1.0]], [[1.0]], [[1.0]], dt=1.0))


def test_batch_equals_single_runs(dual):
    sys, obs = dual
    t = np.arange(2000) * 1e-3
    ref = np.sin(3 * t) + 1.5
    faults = np.stack([np.where(t > 0.5, a, 0.0) for a in (0.3, -0.6, 1.0)])[:, None, :]
    plant = LinearPlant(sys, Dd=PAPER_DD)
    kw = dict(timepts=t, reference=ref, Fs=TWO_SENSOR_FS, initial_state=[1.5, 0, 0],
              threshold=0.05)
    batch = simulate_closed_loop(plant, obs, PAPER_GAINS, fault=faults, **kw)
    for i in range(3):
        one = simulate_closed_loop(plant, obs, PAPER_GAINS, fault=faults[i], **kw)
        np.testing.assert_allclose(batch.position[i], one.position[0], rtol=0, atol=1e-12)
        np.testing.assert_allclose(batch.shat[i], one.shat[0], rtol=0, atol=1e-12)


def test_dual_sensor_compensation_removes_fault(dual):
    sys, obs = dual
    t = np.arange(3000) * 1e-3
    s = np.where(t > 1.0, 0.8, 0.0)
    plant = LinearPlant(sys)
    res = simulate_closed_loop(plant, obs, PAPER_GAINS, timepts=t, reference=1.5, fault=s,
                               Fs=TWO_SENSOR_FS, initial_state=[1.5, 0, 0], sftc=[True, False],
                               threshold=0.05)
    on, off = 0, 1
    # the estimate is exact on the exact model: compensation removes the fault entirely
    np.testing.assert_allclose(res.shat[on, 0], s, atol=1e-9)
    assert np.abs(res.position[on] - 1.5).max() < 1e-9
    assert res.alarm[on, t > 1.0].all() and not res.alarm[on, t < 1.0].any()
    # without compensation the PID follows the faulty sensor: the piston moves by -s
    np.testing.assert_allclose(res.position[off, -1], 1.5 - 0.8, atol=1e-2)
    resp = res.to_response(on)
    assert "shat[0]" in resp.output_labels and resp.outputs.shape[1] == t.size


def test_bad_signals_rejected(dual):
    sys, obs = dual
    t = np.arange(10) * 1e-3
    plant = LinearPlant(sys)
    with pytest.raises(ValueError, match=r"fault must broadcast to shape"):
        simulate_closed_loop(plant, obs, PAPER_GAINS, timepts=t, reference=1.0,
                             fault=np.zeros(7), Fs=TWO_SENSOR_FS, threshold=0.05)
    with pytest.raises(ValueError, match="reference must be finite"):
        simulate_closed_loop(plant, obs, PAPER_GAINS, timepts=t, reference=np.nan,
                             fault=np.zeros(10), Fs=TWO_SENSOR_FS, threshold=0.05)
    with pytest.raises(ValueError, match="Fs must have 2 rows"):
        simulate_closed_loop(plant, obs, PAPER_GAINS, timepts=t, reference=1.0,
                             fault=np.zeros(10), Fs=[[1.0]], threshold=0.05)
    with pytest.raises(ValueError, match=r"reference must be an array of numbers .*; found "
                                         r"\[\[1, 2\], \[3\]\]"):
        simulate_closed_loop(plant, obs, PAPER_GAINS, timepts=t, reference=[[1, 2], [3]],
                             Fs=TWO_SENSOR_FS, threshold=0.05)
    with pytest.raises(ValueError, match=r"disturbance must be an array of numbers .*; found 'x'"):
        simulate_closed_loop(LinearPlant(sys, Dd=[[0], [0], [1.0]]), obs, PAPER_GAINS,
                             timepts=t, reference=1.0, disturbance="x", Fs=TWO_SENSOR_FS,
                             threshold=0.05)
    with pytest.raises(ValueError, match="initial_state must be finite"):
        simulate_closed_loop(plant, obs, PAPER_GAINS, timepts=t, reference=1.0,
                             initial_state=[np.nan, 0, 0], Fs=TWO_SENSOR_FS, threshold=0.05)
    for bad in ("off", 2, [True, 0.5]):  # a string is truthy; 2 and 0.5 are not on/off
        with pytest.raises(ValueError, match="sftc must be a bool or an array of bool"):
            simulate_closed_loop(plant, obs, PAPER_GAINS, timepts=t, reference=1.0,
                                 sftc=bad, Fs=TWO_SENSOR_FS, threshold=0.05)
    # the observer's first estimate [x; s] (4 entries), per run or for every run
    kw = dict(timepts=t, reference=1.0, Fs=TWO_SENSOR_FS, threshold=0.05)
    with pytest.raises(ValueError, match=r"observer_initial must be .* of shape \(4,\) or "
                                         r"\(1, 4\); found shape \(3,\)"):
        simulate_closed_loop(plant, obs, PAPER_GAINS, observer_initial=np.zeros(3), **kw)
    with pytest.raises(ValueError, match=r"found shape \(2, 4\)"):
        simulate_closed_loop(plant, obs, PAPER_GAINS, observer_initial=np.zeros((2, 4)), **kw)
    with pytest.raises(ValueError, match=r"found \['a', 'b'\]"):
        simulate_closed_loop(plant, obs, PAPER_GAINS, observer_initial=["a", "b"], **kw)
    with pytest.raises(ValueError, match="observer_initial must be finite"):
        simulate_closed_loop(plant, obs, PAPER_GAINS, observer_initial=[np.nan, 0, 0, 0],
                             **kw)
    for backend in ("numpy", "auto"):  # a valid one is taken as it is
        sig = simulate_closed_loop(plant, obs, PAPER_GAINS, observer_initial=[1, 0, 0, 0.5],
                                   backend=backend, **kw)
        np.testing.assert_allclose(sig.xhat[0, :, 0], [1, 0, 0], atol=1e-12)
        np.testing.assert_allclose(sig.shat[0, :, 0], [0.5], atol=1e-12)


# --------------------------------------------------------------------------- sensor_fault hook
class _FaultedPlant:
    """Test oracle: faults applied by wrapping the plant, as the campaign did before the
    hook (its former ``FaultedPlant``): ``output(x_k)`` is the faulty noisy measurement
    of step k, k counted by ``step`` calls."""

    def __init__(self, plant, injector, noise):
        self._plant, self._inj, self._noise = plant, injector, noise
        self.fault = np.zeros((injector.N, injector.Fs.shape[1], injector.T))
        self._k, self._state, self._cache = 0, injector.start(), None

    def __getattr__(self, name):
        return getattr(self._plant, name)

    def output(self, x):
        if self._cache is None or self._cache[0] != self._k:
            y = self._plant.output(x) + self._noise[:, :, self._k]
            yf, s, self._state = self._inj.step(self._k, y, self._state)
            self.fault[:, :, self._k] = s
            self._cache = (self._k, yf)
        return self._cache[1]

    def step(self, x, u, d):
        self._k += 1
        return self._plant.step(x, u, d)


@pytest.mark.parametrize("kind", ["stuck_at", "gain", "bias"])
def test_sensor_fault_hook_equals_the_plant_wrapper(dual, kind):
    """The hook gives exactly the numbers of faults applied by wrapping the plant."""
    from sftc import campaign as cp
    from sftc import faults

    sys, obs = dual
    t = np.arange(800) * 1e-3
    make = dict(stuck_at=lambda: faults.stuck_at(t, t_on=0.2, t_off=0.5),
                gain=lambda: faults.gain(t, t_on=0.2, factor=1.3),
                bias=lambda: faults.bias(t, t_on=0.2, magnitude=0.4))[kind]
    fs = [make(), make()]
    noise = 1e-3 * np.random.default_rng(3).standard_normal((2, 2, t.size))
    kw = dict(timepts=t, reference=1.5 + 0.5 * t, Fs=TWO_SENSOR_FS, initial_state=[1.5, 0, 0],
              threshold=0.05, sftc=[True, False])
    wrapped = _FaultedPlant(LinearPlant(sys), cp.SensorFaultInjector(fs, TWO_SENSOR_FS), noise)
    ref = simulate_closed_loop(wrapped, obs, PAPER_GAINS, fault=np.zeros((2, 1, t.size)), **kw)
    got = simulate_closed_loop(sys, obs, PAPER_GAINS, noise=noise,
                               sensor_fault=cp.SensorFaultInjector(fs, TWO_SENSOR_FS), **kw)
    for name in ("position", "measured", "shat", "alarm", "control", "residual"):
        np.testing.assert_array_equal(getattr(got, name), getattr(ref, name), err_msg=name)
    np.testing.assert_array_equal(got.fault, wrapped.fault)
    assert got.alarm[0].any()  # the fault is seen


def test_sensor_fault_hook_stuck_sensor_is_held(dual):
    sys, obs = dual

    class Stuck:  # sensor 0 frozen from step 100 on
        def start(self):
            return None

        def step(self, k, y, held):
            if k < 100:
                return y, np.zeros((len(y), 1)), None
            held = y[:, 0].copy() if held is None else held
            yf = y.copy()
            yf[:, 0] = held
            return yf, (yf - y)[:, :1], held

    t = np.arange(400) * 1e-3
    sig = simulate_closed_loop(sys, obs, PAPER_GAINS, timepts=t, reference=1.5 + t,
                               sensor_fault=Stuck(), threshold=0.05, initial_state=[1.5, 0, 0])
    y0 = sig.measured[0, 0]
    assert np.all(y0[100:] == y0[100]) and not np.all(y0[:100] == y0[0])
    np.testing.assert_allclose(sig.fault[0, 0], y0 - sig.measured[0, 1], atol=1e-12)
    # the compensated loop follows the ramp although sensor 0 is stuck
    assert np.abs(sig.position[0, -1] - (1.5 + t[-1])) < 0.05


def test_fault_and_sensor_fault_compose(dual):
    """With both, the hook acts on ``h(x) + Fs s + v``: runs where the hook does nothing
    are bitwise the runs of ``fault`` alone, runs without additive fault bitwise those of
    the hook alone; the recorded fault is the sum; the caller's array is not written."""
    sys, obs = dual
    t = np.arange(300) * 1e-3
    s_add = np.where(t >= 0.1, 0.3, 0.0)
    noise = 1e-3 * np.random.default_rng(3).standard_normal((2, 2, t.size))

    class StuckRow1:  # sensor 0 of run 1 held from step 150; run 0 untouched
        def start(self):
            return None

        def step(self, k, y, held):
            yf = y.copy()
            if k >= 150:
                held = y[1, 0] if held is None else held
                yf[1, 0] = held
            return yf, (yf - y)[:, :1], held

    # the numpy loop for all three (a hook has no compiled loop; the compiled one agrees
    # with it to rounding, not bitwise)
    kw = dict(timepts=t, reference=1.5 + t, threshold=0.05, initial_state=[1.5, 0, 0],
              noise=noise, backend="numpy")
    fault = np.stack([s_add, np.zeros_like(t)])[:, None, :]  # (N, q, T), run 0 only
    given = fault.copy()
    both = simulate_closed_loop(sys, obs, PAPER_GAINS, fault=fault,
                                sensor_fault=StuckRow1(), **kw)
    np.testing.assert_array_equal(fault, given)
    add = simulate_closed_loop(sys, obs, PAPER_GAINS, fault=fault, **kw)
    hook = simulate_closed_loop(sys, obs, PAPER_GAINS, sensor_fault=StuckRow1(), **kw)
    for name in ("position", "measured", "shat", "alarm", "control", "fault"):
        np.testing.assert_array_equal(getattr(both, name)[0], getattr(add, name)[0],
                                      err_msg=name)
        np.testing.assert_array_equal(getattr(both, name)[1], getattr(hook, name)[1],
                                      err_msg=name)
    assert both.alarm[0].any() and both.alarm[1].any()  # both faults are seen


def test_sensor_fault_hook_refusals(dual):
    sys, obs = dual
    t = np.arange(10) * 1e-3
    with pytest.raises(TypeError, match=r"sensor_fault must have methods start\(\)"):
        simulate_closed_loop(sys, obs, PAPER_GAINS, timepts=t, reference=1.0,
                             sensor_fault=lambda k, y: y, threshold=0.05)

    class Wrong(_Identity):
        def step(self, k, y, state):
            return y[:, :1], np.zeros((len(y), 1)), state

    with pytest.raises(ValueError, match=r"must return y of shape \(1, 2\); found \(1, 1\)"):
        simulate_closed_loop(sys, obs, PAPER_GAINS, timepts=t, reference=1.0,
                             sensor_fault=Wrong(), threshold=0.05)

    class WrongS(_Identity):
        def step(self, k, y, state):
            return y, np.zeros((len(y), 2)), state

    with pytest.raises(ValueError, match=r"must return s of shape \(1, 1\) .* found \(1, 2\)"):
        simulate_closed_loop(sys, obs, PAPER_GAINS, timepts=t, reference=1.0,
                             sensor_fault=WrongS(), threshold=0.05)


class _Identity:
    def start(self):
        return None

    def step(self, k, y, state):
        return y, np.zeros((len(y), 1)), state


# --------------------------------------------------------------------------- user plants
def _motor():
    """The DC motor with two encoders of issue 14 (radians), an observer for encoder 0."""
    P = ct.c2d(ct.ss([[0, 1], [0, -10]], [[0], [20]], [[1, 0], [1, 0]], 0), 1e-3)
    obs = sftc.design_uio(P, Fs=[[1], [0]], region=sftc.Disk(0.5, 0.45))
    return P, obs


@pytest.fixture(scope="module")
def motor():
    return _motor()


MOTOR_GAINS = dict(Kp=20.0, Ki=5.0, Kd=0.5)


def test_statespace_plant_is_accepted_and_compensated(motor):
    """Finding 1: a user's StateSpace runs as it is (it used to fail in output(x))."""
    P, obs = motor
    t = np.arange(2000) * 1e-3
    s = np.where(t >= 0.5, 0.2, 0.0)  # 0.2 rad bias on encoder 0
    kw = dict(timepts=t, reference=1.0, fault=np.stack([s, s, 0 * s]), threshold=0.02,
              sftc=[True, False, True])
    sig = simulate_closed_loop(P, obs, MOTOR_GAINS, **kw)
    ref = simulate_closed_loop(sftc.LinearPlant(P), obs, MOTOR_GAINS, **kw)
    np.testing.assert_array_equal(sig.position, ref.position)
    assert sig.alarm[0, t >= 0.5].all() and not sig.alarm[0, t < 0.5].any()
    assert not sig.alarm[2].any()
    # compensated: the exact model estimates the bias exactly, the loop does not see it
    np.testing.assert_allclose(sig.position[0], sig.position[2], rtol=0, atol=1e-9)
    # uncompensated: the PID follows the biased encoder, 0.2 rad off
    assert abs(sig.position[1, -1] - (sig.position[2, -1] - 0.2)) < 1e-2


def test_multi_input_plant_with_feedthrough_and_wide_Dd_matches_python_control():
    """Inputs u[1:], D from them and a 2-column Dd, replayed open loop by python-control."""
    rng = np.random.default_rng(4)
    A = np.array([[0.9, 0.1], [0.0, 0.8]])
    sys = ct.ss(A, [[0.0, 0.3], [1.0, 0.0]], [[1.0, 0.0], [1.0, 0.0]],
                [[0.0, 0.5], [0.0, 0.0]], dt=0.01)
    Dd = rng.standard_normal((2, 2))
    T = 300
    t = np.arange(T) * 0.01
    dist = rng.standard_normal((3, T))  # u[1], then the two columns of Dd
    sig = simulate_closed_loop(sys, None, dict(Kp=0.5, Ki=0.1, Kd=0.0), timepts=t,
                               reference=np.sin(t), disturbance=dist, Dd=Dd, feedback=1)
    full = ct.ss(A, np.hstack([sys.B, Dd]), sys.C, np.hstack([sys.D, np.zeros((2, 2))]),
                 dt=0.01)
    replay = ct.forced_response(full, t, np.vstack([sig.control[0], dist]), X0=[0, 0])
    np.testing.assert_allclose(sig.states[0], replay.states, rtol=0, atol=1e-12)
    np.testing.assert_allclose(sig.measured[0], replay.outputs, rtol=0, atol=1e-12)


def test_nonlinear_iosystem_plant_equals_the_statespace(motor):
    P, obs = motor
    A, B, C = P.A, P.B, P.C

    def upd(t, x, u, params):  # works on (n,) and on (n, N)
        return A @ x + B[:, :1] * u[0] if np.ndim(x) == 2 else A @ x + B[:, 0] * u[0]

    def upd_scalar(t, x, u, params):  # float() forces the per-run loop
        return A @ x + B[:, 0] * float(u[0])

    t = np.arange(600) * 1e-3
    kw = dict(timepts=t, reference=[[1.0], [0.5]] + 0 * t, fault=0.1 * (t > 0.2),
              threshold=0.02)
    ref = simulate_closed_loop(P, obs, MOTOR_GAINS, backend="numpy", **kw)
    for f, vec in ((upd, True), (upd_scalar, False)):
        nl = ct.nlsys(f, lambda t, x, u, p: C @ x, states=2, inputs=1, outputs=2, dt=1e-3)
        plant = sftc.NonlinearPlant(nl)
        got = simulate_closed_loop(plant, obs, MOTOR_GAINS, **kw)
        assert plant.vectorized is vec
        np.testing.assert_allclose(got.position, ref.position, rtol=0, atol=1e-12)
        np.testing.assert_allclose(got.shat, ref.shat, rtol=0, atol=1e-9)
    nl = ct.nlsys(upd, lambda t, x, u, p: C @ x + u[0], states=2, inputs=1, outputs=2,
                  dt=1e-3)
    with pytest.raises(ValueError, match=r"output function depends on u\[0\]"):
        simulate_closed_loop(nl, obs, MOTOR_GAINS, **kw)


# --------------------------------------------------------------------------- refusals
def test_continuous_time_plant_refused(motor):
    """Finding 2: a continuous plant used to give NaN positions without a word."""
    _, obs = motor
    Pc = ct.ss([[0, 1], [0, -10]], [[0], [20]], [[1, 0], [1, 0]], 0)
    t = np.arange(100) * 1e-3
    with pytest.raises(ValueError, match=r"plant must be discrete-time .* control.c2d"):
        simulate_closed_loop(Pc, obs, MOTOR_GAINS, timepts=t, reference=1.0, threshold=0.02)
    with pytest.raises(ValueError, match=r"discrete-time"):
        LinearPlant(Pc)
    nl = ct.nlsys(lambda t, x, u, p: -x, None, states=2, inputs=1, outputs=2)
    with pytest.raises(ValueError, match=r"discrete-time"):
        simulate_closed_loop(nl, obs, MOTOR_GAINS, timepts=t, reference=1.0, threshold=0.02)

    class ContinuousObserver:
        dt = 0
    with pytest.raises(ValueError, match=r"observer is continuous-time \(dt=0\)"):
        simulate_closed_loop(sftc.LinearPlant(_motor_without_dt()), ContinuousObserver(),
                             MOTOR_GAINS, timepts=t, reference=1.0, threshold=0.02)


def _motor_without_dt():
    return ct.ss([[1.0, 1e-3], [0, 0.99]], [[0], [0.02]], [[1, 0], [1, 0]], 0, dt=True)


def test_sampling_time_mismatches_refused(motor):
    """Finding 2: timepts at 10 ms with a 1 ms observer used to be accepted."""
    P, obs = motor
    t10 = np.arange(100) * 1e-2
    with pytest.raises(ValueError, match=r"plant has dt=0.001, but timepts has spacing 0.01"):
        simulate_closed_loop(P, obs, MOTOR_GAINS, timepts=t10, reference=1.0, threshold=0.02)
    with pytest.raises(ValueError, match=r"observer has dt=0.001, but timepts has spacing 0.01"):
        simulate_closed_loop(_motor_without_dt(), obs, MOTOR_GAINS, timepts=t10,
                             reference=1.0, threshold=0.02)
    t = np.arange(100) * 1e-3
    with pytest.raises(ValueError, match=r"pid has dt=0.002, but timepts has spacing"):
        simulate_closed_loop(P, obs, sftc.PID(1.0, 0.0, 0.0, dt=2e-3), timepts=t,
                             reference=1.0, threshold=0.02)
    with pytest.raises(ValueError, match="timepts must be uniformly spaced"):
        simulate_closed_loop(P, obs, MOTOR_GAINS, timepts=np.r_[t, 0.2], reference=1.0,
                             threshold=0.02)


def test_observer_shape_mismatches_refused(motor):
    P, obs = motor
    t = np.arange(50) * 1e-3
    P3 = ct.ss(P.A, P.B, np.vstack([P.C, P.C[:1]]), 0, dt=1e-3)
    with pytest.raises(ValueError, match="observer has 2 measurements .* the plant has 3"):
        simulate_closed_loop(P3, obs, MOTOR_GAINS, timepts=t, reference=1.0, threshold=0.02)
    P1 = ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=1e-3)
    with pytest.raises(ValueError, match="designed for a model with 2 states; the plant has 1"):
        simulate_closed_loop(P1, obs, MOTOR_GAINS, timepts=t, reference=1.0, threshold=0.02)
    P2in = ct.ss(P.A, np.hstack([P.B, P.B, P.B]), P.C, 0, dt=1e-3)
    obs2 = sftc.design_uio(ct.ss(P.A, np.hstack([P.B, P.B]), P.C, 0, dt=1e-3), Fs=[[1], [0]],
                           region=sftc.Disk(0.5, 0.45))
    with pytest.raises(ValueError, match=r"plant inputs u\[1\], u\[2\] are driven by no loop "
                                         r"and not given: pass them in disturbance="):
        simulate_closed_loop(P2in, obs2, MOTOR_GAINS, timepts=t, reference=1.0,
                             threshold=0.02)
    with pytest.raises(ValueError, match="observer has 2 known inputs; expected 1 .* or 3"):
        simulate_closed_loop(P2in, obs2, MOTOR_GAINS, timepts=t, reference=1.0,
                             threshold=0.02, disturbance=np.zeros((2, t.size)))


def test_threshold_required_and_explained(motor):
    """Finding 3: the case study's 0.05 (mm) silently never fired on a plant in radians."""
    P, obs = motor
    t = np.arange(50) * 1e-3
    with pytest.raises(ValueError, match=r"threshold is required .* units of y. Choose it "
                                         r"above the peak fault-free residual"):
        simulate_closed_loop(P, obs, MOTOR_GAINS, timepts=t, reference=1.0, fault=0.01)


def test_pid_object_settings_are_kept(motor):
    P, obs = motor
    t = np.arange(300) * 1e-3
    pid = sftc.PID(**MOTOR_GAINS, dt=1e-3, derivative="measurement", output_limits=(-2, 2))
    sig = simulate_closed_loop(P, obs, pid, timepts=t, reference=1.0, threshold=0.02)
    ref = sftc.PID(**MOTOR_GAINS, dt=1e-3, derivative="measurement", output_limits=(-2, 2))
    u = [ref.step(1.0, y) for y in sig.feedback[0]]
    np.testing.assert_allclose(sig.control[0], u, rtol=0, atol=1e-12)
    assert sig.control[0].max() == 2.0  # saturated: the limits were applied


def test_large_finite_signals_accepted(dual):
    # finite values whose sum overflows are finite: accepted without a warning (the
    # suite turns none into errors, so check explicitly); one inf among them refused
    sys, obs = dual
    t = np.arange(10) * 1e-3
    plant = LinearPlant(sys)
    big = np.full(10, 1e308)  # through Fs = 0: the loop itself stays finite
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sig = simulate_closed_loop(plant, None, PAPER_GAINS, timepts=t, reference=0.0,
                                   fault=big, Fs=np.zeros((2, 1)))
    assert np.all(sig.fault == 1e308)
    big[3] = np.inf
    with pytest.raises(ValueError, match="fault must be finite"):
        simulate_closed_loop(plant, None, PAPER_GAINS, timepts=t, reference=0.0,
                             fault=big, Fs=np.zeros((2, 1)))
