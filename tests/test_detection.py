import numpy as np
import pytest

from sftc.detection import SensorFaultCompensator


def comp(**kw):
    return SensorFaultCompensator(Fs=[[1.0], [0.0]], C=[[1.0, 0.0], [1.0, 0.0]], **kw)


def test_fault_residual_sees_the_fault_paper_residual_does_not():
    c_fault, c_paper = comp(residual="fault", threshold=0.1), comp(residual="paper", threshold=0.1)
    x, s = np.array([2.0, 0.0]), 0.7
    y = np.array([[x[0] + s, x[0]]])
    xhat = np.array([[x[0], x[1], s]])  # a perfect estimate, fault included
    np.testing.assert_allclose(c_fault.residual(y, xhat), [[0.7, 0.0]])
    np.testing.assert_allclose(c_paper.residual(y, xhat), [[0.0, 0.0]])  # (55) is blind


def test_switching_at_threshold():
    c = comp(threshold=0.1)
    r = np.array([[0.1, 0.0], [0.1000001, 0.0], [0.0, -0.2], [0.05, 0.05]])
    np.testing.assert_array_equal(c.alarm(r), [False, True, True, False])


def test_compensation_only_where_alarm_and_enabled():
    c = comp(threshold=0.1)
    y = np.array([[1.5, 1.0], [1.5, 1.0]])
    xhat = np.array([[1.0, 0.0, 0.5], [1.0, 0.0, 0.5]])
    alarm = np.array([True, False])
    np.testing.assert_allclose(c.compensate(y, xhat, alarm), [[1.0, 1.0], [1.5, 1.0]])
    off = comp(threshold=0.1, enabled=False)
    np.testing.assert_allclose(off.compensate(y, xhat, alarm), y)


def test_threshold_has_no_default():
    """Issue 14 finding 3: no case-study threshold (0.05 mm) silently applied elsewhere."""
    with pytest.raises(TypeError, match="threshold"):
        comp()


@pytest.mark.parametrize("kw, exc, match", [
    (dict(threshold=-1.0), ValueError, "threshold must be a finite non-negative number"),
    (dict(residual="raw"), ValueError, "residual must be one of 'fault', 'paper'; found 'raw'"),
])
def test_bad_arguments(kw, exc, match):
    with pytest.raises(exc, match=match):
        comp(**{"threshold": 0.1, **kw})


def test_iosystem_name_checked():
    with pytest.raises(TypeError, match="name must be a str; found int"):
        comp(threshold=0.1).to_iosystem(name=3)


def test_C_shape_checked():
    with pytest.raises(ValueError, match=r"C has the wrong shape: expected 2 x any, found 1 x 2"):
        SensorFaultCompensator(Fs=[[1.0], [0.0]], C=[[1.0, 0.0]], threshold=0.1)


def test_hold_keeps_compensation_on_after_the_last_alarm():
    # reference: on at k iff some alarm in [k - hold, k]
    rng = np.random.default_rng(5)
    alarms = rng.random((4, 300)) < 0.05
    for hold in (0, 1, 7):
        c = comp(threshold=0.1, hold=hold)
        left, on = None, np.zeros_like(alarms)
        for k in range(alarms.shape[1]):
            on[:, k], left = c.switch(alarms[:, k], left)
        want = np.array([[alarms[i, max(0, k - hold):k + 1].any() for k in range(300)]
                         for i in range(4)])
        np.testing.assert_array_equal(on, want)


def test_hold_in_the_iosystem_is_the_switch():
    import control as ct

    c = comp(threshold=0.1, hold=3)
    io = c.to_iosystem(dt=0.1)
    assert io.state_labels == ["hold_left"]
    T = 12
    r0 = np.where(np.isin(np.arange(T), [2, 8]), 0.5, 0.0)  # alarms at samples 2 and 8
    y = np.vstack([1.0 + r0, np.ones(T)])
    xhat = np.tile([[1.0], [0.0], [0.4]], (1, T))
    out = ct.input_output_response(io, np.arange(T) * 0.1, np.vstack([y, xhat]))
    compensated = out.outputs[0] < y[0] - 0.2  # yc = y - 0.4 while on
    left, want = None, []
    for k in range(T):
        on, left = c.switch(np.array([r0[k] > 0.1]), left)
        want.append(bool(on[0]))
    np.testing.assert_array_equal(compensated, want)
    assert want == [False, False, True, True, True, True, False, False, True, True, True,
                    True]
    with pytest.raises(ValueError, match="hold > 0 has a state: dt must be discrete"):
        c.to_iosystem(dt=0)


@pytest.mark.parametrize("bad", [-1, 1.5, "2", True])
def test_hold_is_a_count(bad):
    with pytest.raises(ValueError, match=f"hold must be an int >= 0; found {bad!r}"):
        comp(threshold=0.1, hold=bad)
