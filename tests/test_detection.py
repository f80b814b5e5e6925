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
