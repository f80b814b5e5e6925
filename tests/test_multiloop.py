"""Several loops, or any controller: a list of PIDs, a python-control controller, hold.

The plant is the quadruple-tank process of Johansson (2000), "The quadruple-tank
process: a multivariable laboratory process with an adjustable zero", IEEE Trans.
Control Syst. Technol. 8(3), linearised at the minimum-phase operating point P- (his
Table I and II), in deviation variables, sampled at 1 s: inputs the two pump voltages,
four level sensors (``kc h_i``, volts), the sensor of tank 1 faulty. Two PI loops
(his decentralised design for P-: K = 3.0, Ti = 30 s and K = 2.7, Ti = 40 s) drive
``u[0]`` from ``y[0]`` and ``u[1]`` from ``y[1]``.
"""

import control as ct
import numpy as np
import pytest

import sftc
from sftc.detection import SensorFaultCompensator
from sftc.simulate import simulate_closed_loop

FIELDS = ("position", "measured", "compensated", "feedback", "xhat", "shat", "residual",
          "control", "states")
PI = [dict(Kp=3.0, Ki=3.0 / 30.0, Kd=0.0), dict(Kp=2.7, Ki=2.7 / 40.0, Kd=0.0)]
T = 600
FAULT = 0.5  # V: a bias on the sensor of tank 1 from t = 200 s


def quadruple_tank():
    """Johansson's (2000) linearised quadruple tank at P-, discretised (ZOH, 1 s)."""
    A_t = np.array([28.0, 32.0, 28.0, 32.0])          # cm^2
    a_o = np.array([0.071, 0.057, 0.071, 0.057])      # cm^2
    h0 = np.array([12.4, 12.7, 1.8, 1.4])             # cm
    k, gam, kc, g = np.array([3.33, 3.35]), np.array([0.70, 0.60]), 0.50, 981.0
    Tc = A_t / a_o * np.sqrt(2 * h0 / g)              # time constants, s
    A = np.diag(-1 / Tc)
    A[0, 2] = A_t[2] / (A_t[0] * Tc[2])
    A[1, 3] = A_t[3] / (A_t[1] * Tc[3])
    B = np.array([[gam[0] * k[0] / A_t[0], 0], [0, gam[1] * k[1] / A_t[1]],
                  [0, (1 - gam[1]) * k[1] / A_t[2]], [(1 - gam[0]) * k[0] / A_t[3], 0]])
    return ct.c2d(ct.ss(A, B, kc * np.eye(4), 0), 1.0)


@pytest.fixture(scope="module")
def tank():
    P = quadruple_tank()
    Fs = np.array([[1.0], [0.0], [0.0], [0.0]])
    # tank 1's mode (0.984) is seen only through the faulty sensor: it stays in F
    obs = sftc.design_uio(P, Fs=Fs, region=sftc.Disk(0.0, 0.99))
    return P, Fs, obs


def _kw(N=3, seed=0, **extra):
    rng = np.random.default_rng(seed)
    t = np.arange(T) * 1.0
    ref = np.vstack([0.5 * (t >= 20), -0.3 * (t >= 100)])         # (loops, T), volts
    fault = np.where(t >= 200, FAULT, 0.0)
    kw = dict(timepts=t, reference=ref, fault=fault, threshold=0.1,
              noise=0.01 * rng.standard_normal((N, 4, T)), sftc=[True, False, True][:N],
              feedback=[0, 1], control_inputs=[0, 1])
    kw.update(extra)
    return kw


def _assert_same(a, b, tol, fields=FIELDS):
    for f in fields:
        np.testing.assert_allclose(getattr(a, f), getattr(b, f), rtol=0, atol=tol, err_msg=f)
    np.testing.assert_array_equal(a.alarm, b.alarm)
    np.testing.assert_array_equal(a.compensating, b.compensating)


def test_two_pi_loops_compensate_the_faulty_level_sensor(tank):
    P, Fs, obs = tank
    sig = simulate_closed_loop(P, obs, PI, backend="numpy", **_kw())
    assert sig.control.shape == (3, 2, T) and sig.feedback.shape == (3, 2, T)
    assert sig.reference.shape == (3, 2, T) and sig.states.shape == (3, 4, T)
    late = slice(450, T)
    # the fault is estimated and, where compensation is on, removed from the feedback
    np.testing.assert_allclose(sig.shat[0, 0, late], FAULT, atol=0.05)
    assert sig.alarm[:, late].all()
    y1 = 0.5 * sig.states[:, 0, late]  # the true level of tank 1, in sensor volts
    assert np.abs(y1[0] - 0.5).max() < 0.05 and np.abs(y1[2] - 0.5).max() < 0.05
    # without compensation the PI drives the *measured* level to the reference: the
    # true level is off by the bias
    assert abs(y1[1].mean() - (0.5 - FAULT)) < 0.05
    # loop 1 tracks its reference in every run (its sensor is healthy)
    assert np.abs(0.5 * sig.states[:, 1, late] + 0.3).max() < 0.05


def test_two_pi_loops_compiled_equals_numpy(tank):
    pytest.importorskip("numba")
    P, Fs, obs = tank
    for hold, N in ((0, 3), (7, 3), (7, 9)):  # 9 >= 8: the parallel kernel
        kw = _kw(N=N, hold=hold, sftc=np.arange(N) % 3 > 0)
        ref = simulate_closed_loop(P, obs, PI, backend="numpy", **kw)
        fast = simulate_closed_loop(P, obs, PI, backend="numba", **kw)
        # both loops evaluate the same sums in a different order (BLAS products in
        # numpy, left to right in the kernel): a few ulps per step; the closed loop
        # is stable, so they stay at rounding level (|x| ~ 1, T = 600)
        _assert_same(ref, fast, 1e-12)
        assert ref.alarm.any() and not ref.alarm.all()


def test_hold_keeps_compensation_on_after_the_last_alarm(tank):
    """``compensating`` is the switch of SensorFaultCompensator.switch applied to the
    raw alarm, per run; ``alarm`` stays the raw alarm of (56)."""
    P, Fs, obs = tank
    t = np.arange(T) * 1.0
    # a fault that comes and goes: the alarm falls and the hold must bridge it
    fault = FAULT * ((t >= 200) & (t < 260)) + FAULT * ((t >= 300) & (t < 340))
    hold = 25
    for backend in ("numpy", "auto"):
        sig = simulate_closed_loop(P, obs, PI, backend=backend,
                                   **_kw(fault=fault, hold=hold))
        comp = SensorFaultCompensator(Fs, obs.plant_C, threshold=0.1, hold=hold)
        left, on = None, np.zeros_like(sig.alarm)
        for k in range(T):
            on[:, k], left = comp.switch(sig.alarm[:, k], left)
        np.testing.assert_array_equal(sig.compensating, on & np.array([True, False, True])[:, None])
        assert (sig.compensating[0] & ~sig.alarm[0]).any()  # the hold did something
    no_hold = simulate_closed_loop(P, obs, PI, **_kw(fault=fault))
    np.testing.assert_array_equal(no_hold.compensating,
                                  no_hold.alarm & np.array([True, False, True])[:, None])


def _pi_statespace(gains, dt=1.0):
    """The PIs of sftc.PID (backward Euler integral, Kd = 0) as one discrete StateSpace
    with inputs [r0, r1, y0, y1] and outputs [u0, u1]: x+ = x + Ki dt e, u = x +
    (Kp + Ki dt) e."""
    ki = np.array([g["Ki"] * dt for g in gains])
    kp = np.array([g["Kp"] for g in gains])
    E = np.hstack([np.eye(2), -np.eye(2)])  # e = r - y
    return ct.ss(np.eye(2), np.diag(ki) @ E, np.eye(2), np.diag(kp + ki) @ E, dt=dt)


def test_statespace_controller_equals_the_list_of_pids(tank):
    """The two PIs written as one StateSpace give the PIDs' numbers (an independent
    implementation of the same law); a NonlinearIOSystem of the same law, vectorised
    across runs, gives the StateSpace's."""
    P, Fs, obs = tank
    kw = _kw()
    pids = simulate_closed_loop(P, obs, PI, backend="numpy", **kw)
    K = _pi_statespace(PI)
    ss = simulate_closed_loop(P, obs, K, **kw)
    # same law, different order of the sums (x + (Kp + Ki dt) e vs Kp e + (I + Ki dt e))
    _assert_same(pids, ss, 1e-9)

    def upd(t, x, u, params):
        return np.asarray(x) + K.B @ np.asarray(u)

    def out(t, x, u, params):
        return np.asarray(x) + K.D @ np.asarray(u)

    nl = ct.nlsys(upd, out, states=2, inputs=4, outputs=2, dt=1.0)
    _assert_same(ss, simulate_closed_loop(P, obs, nl, **kw), 1e-12)


def test_mimo_controller_through_ftc_interconnect(tank):
    """A decoupling MIMO controller (static decoupler G(1)^-1 before two integrators):
    simulate_closed_loop and ftc_interconnect give the same numbers."""
    P, Fs, obs = tank
    G0 = np.asarray(ct.dcgain(P))[:2]  # y0, y1 from u0, u1 at steady state
    Dc = np.linalg.inv(G0)
    E = np.hstack([np.eye(2), -np.eye(2)])
    K = ct.ss(np.eye(2), 0.02 * E, Dc, 0.1 * Dc @ E, dt=1.0)
    t = np.arange(T) * 1.0
    ref = np.vstack([0.5 * (t >= 20), -0.3 * (t >= 100)])
    fault = np.where(t >= 200, FAULT, 0.0)
    sig = simulate_closed_loop(P, obs, K, timepts=t, reference=ref, fault=fault,
                               threshold=0.1, feedback=[0, 1], hold=3)
    loop = sftc.ftc_interconnect(P, obs, K, threshold=0.1, feedback=[0, 1], hold=3)
    assert loop.input_labels == ["y_r[0]", "y_r[1]", "s[0]"]
    resp = ct.input_output_response(loop, t, np.vstack([ref, fault]))
    out = dict(zip(loop.output_labels, resp.outputs))
    for i in range(2):
        np.testing.assert_allclose(out[f"u[{i}]"], sig.control[0, i], rtol=0, atol=1e-9)
    np.testing.assert_allclose(out["shat[0]"], sig.shat[0, 0], rtol=0, atol=1e-9)
    np.testing.assert_array_equal(out["alarm"] > 0.5, sig.alarm[0])
    np.testing.assert_allclose(0.5 * sig.states[0, :2, -1], [0.5, -0.3], atol=0.02)


def test_two_pids_through_ftc_interconnect(tank):
    P, Fs, obs = tank
    t = np.arange(300) * 1.0
    ref = np.vstack([0.5 * (t >= 20), -0.3 * (t >= 100)])
    fault = np.where(t >= 150, FAULT, 0.0)
    sig = simulate_closed_loop(P, obs, PI, timepts=t, reference=ref, fault=fault,
                               threshold=0.1, feedback=[0, 1], control_inputs=[0, 1])
    loop = sftc.ftc_interconnect(P, obs, PI, threshold=0.1, feedback=[0, 1],
                                 control_inputs=[0, 1])
    resp = ct.input_output_response(loop, t, np.vstack([ref, fault]))
    out = dict(zip(loop.output_labels, resp.outputs))
    for i in range(2):
        np.testing.assert_allclose(out[f"u[{i}]"], sig.control[0, i], rtol=0, atol=1e-9)
        np.testing.assert_allclose(out[f"yc[{i}]"], sig.feedback[0, i], rtol=0, atol=1e-9)


def test_one_loop_on_the_second_input_with_the_first_given(tank):
    """control_inputs=[1]: the PID drives u[1] and u[0] is the exogenous signal; the
    same numbers as the plant with its inputs swapped and the PID on u[0]."""
    P, Fs, obs = tank
    t = np.arange(300) * 1.0
    d = 0.2 * np.sin(t / 30)
    kw = dict(timepts=t, reference=-0.3 * (t >= 20), fault=np.where(t >= 150, FAULT, 0.0),
              threshold=0.1, feedback=1, disturbance=d)
    a = simulate_closed_loop(P, obs, PI[1], control_inputs=[1], backend="numpy", **kw)
    Psw = ct.ss(P.A, P.B[:, ::-1], P.C, 0, dt=1.0)
    obs_sw = sftc.design_uio(Psw, Fs=Fs, region=sftc.Disk(0.0, 0.99))
    b = simulate_closed_loop(Psw, obs_sw, PI[1], backend="numpy", **kw)
    for f in ("states", "control", "measured"):
        np.testing.assert_allclose(getattr(a, f), getattr(b, f), rtol=0, atol=1e-9)
    assert a.control.shape == (1, 300)  # one PID: the one-loop shapes
    if sftc._kernels.numba_available():
        # an observer on the controlled input only (u[0] unknown to it): the compiled
        # loop covers it, u[0] entering the plant as its disturbance channel
        obs1 = sftc.design_uio(ct.ss(P.A, P.B[:, [1]], P.C, 0, dt=1.0), Fs=Fs,
                               region=sftc.Disk(0.0, 0.99))
        ref = simulate_closed_loop(P, obs1, PI[1], control_inputs=[1], backend="numpy",
                                   **kw)
        _assert_same(ref, simulate_closed_loop(P, obs1, PI[1], control_inputs=[1],
                                               backend="numba", **kw), 1e-12)


def test_bad_arguments_named(tank):
    P, Fs, obs = tank
    kw = _kw(N=1)
    cases = [
        (dict(pid=PI * 3), r"pid lists 6 PIDs, but the plant has 2 inputs"),
        (dict(feedback=[0, 4]), r"feedback\[1\] must be a measurement index in \[0, 4\); "
                                r"found 4"),
        (dict(feedback=[0]), r"feedback must have one entry per loop \(2\); found 1"),
        (dict(feedback=0), r"feedback must be a list of 2 measurement indices; found 0"),
        (dict(hold=-1), r"hold must be an int >= 0; found -1"),
        (dict(control_inputs=[1, 1]), r"control_inputs must name each plant input once; "
                                      r"found u\[1\] twice"),
        (dict(control_inputs=[0, 2]), r"control_inputs\[1\] must be a plant input index "
                                      r"in \[0, 2\); found 2"),
        (dict(reference=np.zeros((3, T))), r"reference must have one row per loop: shape "
                                           r"\(2, T\) or \(N, 2, T\)"),
        (dict(reference=np.zeros(T)), r"reference must have one row per loop"),
        (dict(pid=[PI[0]], feedback=[0], control_inputs=[0]),
         r"plant input u\[1\] is driven by no loop and not given: pass it in "
         r"disturbance= \(zeros to mean zero\)"),
        (dict(pid=[{"Kp": 1.0}, PI[1]]), r"pid\[0\] must give Kp, Ki and Kd"),
        (dict(pid=[]), r"pid must list at least one PID"),
    ]
    for change, msg in cases:
        args = dict(kw, pid=PI)
        args.update(change)
        pid = args.pop("pid")
        with pytest.raises(ValueError, match=msg):
            simulate_closed_loop(P, obs, pid, **args)
    K = _pi_statespace(PI)
    with pytest.raises(ValueError, match=r"the controller has 4 inputs, the references then "
                                         r"the compensated measurements; feedback gives all 4"):
        simulate_closed_loop(P, obs, K, **dict(kw, feedback=None, control_inputs=None))
    K3 = ct.ss(np.eye(2), np.zeros((2, 4)), np.zeros((3, 2)), 0, dt=1.0)
    with pytest.raises(ValueError, match=r"the controller has 3 outputs; expected 1 to 2"):
        simulate_closed_loop(P, obs, K3, **kw)
    with pytest.raises(ValueError, match=r"control_inputs must have one entry per "
                                         r"controller output \(2\); found 1"):
        simulate_closed_loop(P, obs, K, **dict(kw, control_inputs=[0]))
    with pytest.raises(ValueError, match=r"controller has dt=2.0, but timepts has spacing 1.0"):
        simulate_closed_loop(P, obs, ct.ss(K.A, K.B, K.C, K.D, dt=2.0), **kw)
    with pytest.raises(ValueError, match=r"pid \(a controller system\) must be discrete-time"):
        simulate_closed_loop(P, obs, ct.ss(-np.eye(2), K.B, K.C, K.D), **kw)
    with pytest.raises(TypeError, match=r"pid must be a dict of gains or a sftc.PID, a list "
                                        r"of them or a discrete control.StateSpace"):
        simulate_closed_loop(P, obs, "PI", **kw)
    # one PID keeps its int feedback and its (N, T) signals
    with pytest.raises(ValueError, match=r"feedback must be a measurement index in \[0, 4\)"):
        simulate_closed_loop(P, obs, PI[0], **dict(kw, feedback=7, reference=np.zeros(T),
                                                   control_inputs=None,
                                                   disturbance=np.zeros(T)))


def test_to_response_labels_every_loop(tank):
    P, Fs, obs = tank
    sig = simulate_closed_loop(P, obs, PI[::-1], **_kw(N=1, control_inputs=[1, 0]))
    resp = sig.to_response(0)
    labels = resp.output_labels
    assert labels[:3] == ["y_r[0]", "y_r[1]", "x_true"] and labels[-3:] == ["alarm", "u[1]",
                                                                            "u[0]"]
    np.testing.assert_array_equal(resp.outputs[labels.index("u[1]")], sig.control[0, 0])
    np.testing.assert_array_equal(resp.outputs[labels.index("y_r[1]")], sig.reference[0, 1])


def test_ftc_interconnect_refuses_what_simulate_refuses(tank):
    P, Fs, obs = tank
    with pytest.raises(ValueError, match=r"pid lists 3 PIDs, but the plant has 2 inputs"):
        sftc.ftc_interconnect(P, obs, PI + PI[:1], threshold=0.1)
    with pytest.raises(ValueError, match=r"control_inputs must name each plant input once"):
        sftc.ftc_interconnect(P, obs, PI, threshold=0.1, control_inputs=[0, 0])
    with pytest.raises(ValueError, match=r"hold must be an int >= 0; found -2"):
        sftc.ftc_interconnect(P, obs, PI, threshold=0.1, hold=-2)
    # one PID on u[0]: u[1] is an input of the loop (the exogenous signal)
    loop = sftc.ftc_interconnect(P, obs, PI[0], threshold=0.1)
    assert loop.input_labels == ["y_r", "s[0]", "u[1]"] and loop.output_labels[-1] == "u[0]"
