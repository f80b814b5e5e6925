"""A certified observer that copies slow plant modes open loop is not certified silently.

The fixed poles are the unobservable modes of (Sigma A_bar, C_bar), eigenvalues of
F = Sigma A_bar - L1 C_bar for every gain; with q = p every plant mode is one
(docs/theory.rst, theory-ill-posed). design_uio warns (OpenLoopModeWarning) when one of
them has modulus >= SLOW_MODE_RADIUS.
"""

import warnings

import control as ct
import numpy as np
import pytest

import sftc
from sftc.conditions import SLOW_MODE_RADIUS
from sftc.exceptions import CertificateWarning, OpenLoopModeWarning

#: the issue's plant: a slow 3-state process, every state measured
SLOW_A = np.array([[0.9998, 0.001, 0.0], [0.0, 0.9988, 0.002], [0.0, 0.0, 0.9908]])


@pytest.fixture
def slow_process():
    return ct.ss(SLOW_A, [[0.0], [0.01], [0.02]], np.eye(3), 0, dt=1.0)


def test_every_sensor_faulty_on_a_slow_plant_warns_naming_its_poles(slow_process):
    with pytest.warns(OpenLoopModeWarning) as caught:
        obs = sftc.design_uio(slow_process)          # Fs = I (q = p = 3), unit disk
    assert obs.certificate.ok                          # certified, yet:
    msg = str(caught[0].message)
    for pole in ("0.9998", "0.9988", "0.9908"):
        assert pole in msg
    assert "of the plant (eigenvalues of A)" in msg and "q = p = 3" in msg
    assert "Fs = I is the default" in msg and "UIOExistenceError" in msg
    assert caught[0].filename == __file__              # points at the caller's line
    # the oracle: with q = p, C_bar Sigma = 0 and spec(A) lies in spec(F) for every L1;
    # distinct, well-separated eigenvalues are computed to ~1e-12 here
    poles = np.linalg.eigvals(obs.F)
    for lam in np.diag(SLOW_A):
        assert np.min(np.abs(poles - lam)) < 1e-9


def test_the_suggested_fault_directions_leave_no_slow_fixed_mode(slow_process):
    with pytest.warns(OpenLoopModeWarning) as caught:
        sftc.design_uio(slow_process)
    msg = str(caught[0].message)
    suggested = [j for j in range(3) if f"Fs={[[int(i == j)] for i in range(3)]}" in msg]
    # A is upper triangular: x_0 drives neither x_1 nor x_2, so with sensor 0 faulty no
    # healthy sensor sees x_0 (0.9998 stays fixed); with sensor 1 or 2 faulty, y[0] and
    # the other healthy sensor see every state through the couplings
    assert suggested == [1, 2]
    for j in range(3):
        e = np.eye(3)[:, [j]]
        with warnings.catch_warnings(record=True) as rec:
            warnings.simplefilter("always", OpenLoopModeWarning)
            sftc.design_uio(slow_process, Fs=e)
        assert (len(rec) == 0) == (j in suggested), (j, [str(w.message) for w in rec])


def test_a_fault_free_sensor_that_sees_the_modes_gives_no_warning():
    # the case study's dual-sensor design: N^T y = y[1] observes the plant
    A = [[1, 0.001, 0], [0, 0.9998, 0.0005], [0, -0.2911, 0.2311]]
    sys2 = ct.ss(A, [[0.02], [0], [0]], [[1, 0, 0], [1, 0, 0]], 0, dt=1e-3)
    with warnings.catch_warnings():
        warnings.simplefilter("error", OpenLoopModeWarning)
        obs = sftc.design_uio(sys2, Fs=[[1], [0]], Dd=[[0], [0], [1]],
                              region=sftc.Disk(0.5, 0.45))
    assert sftc.uio_conditions(sys2, Fs=[[1], [0]]).unobservable_modes.size == 0
    assert obs.certificate.ok


def test_fast_fixed_modes_are_accepted_silently():
    # q = p: both modes are fixed poles, but fast ones: the open-loop copy converges
    sys_ = ct.ss(np.diag([0.5, -0.3]), [[1.0], [1.0]], np.eye(2), 0, dt=0.1)
    rep = sftc.uio_conditions(sys_)
    assert rep.ok and sorted(np.round(rep.unobservable_modes.real, 12)) == [-0.3, 0.5]
    with warnings.catch_warnings():
        warnings.simplefilter("error", OpenLoopModeWarning)
        sftc.design_uio(sys_)


@pytest.mark.parametrize("mode, warns", [(SLOW_MODE_RADIUS - 1e-3, False),
                                         (SLOW_MODE_RADIUS + 1e-3, True),
                                         (-(SLOW_MODE_RADIUS + 1e-3), True)])
def test_the_slow_radius_decides(mode, warns):
    sys_ = ct.ss([[mode]], [[1.0]], [[1.0]], 0, dt=0.1)  # one faulty sensor: q = p = 1
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always", OpenLoopModeWarning)
        sftc.design_uio(sys_)
    assert [w.category for w in rec] == ([OpenLoopModeWarning] if warns else [])
    if warns:  # the time constant -1 / ln|z| in samples and seconds
        tau = -1.0 / np.log(abs(mode))
        assert f"time constant {tau:.4g} samples, {tau * 0.1:.4g} s" in str(rec[0].message)


def test_a_slow_mode_the_fault_free_sensors_miss_warns_from_the_problem_too():
    # q = 1 < p = 3: the fault-free sensors y[0], y[2] see x_0 only; x_1 (0.995) is fixed
    sys_ = ct.ss(np.diag([0.5, 0.995]), [[1.0], [1.0]], [[1.0, 0.0], [0.0, 1.0], [1.0, 0.0]],
                 0, dt=0.1)
    Fs = [[0.0], [1.0], [0.0]]
    with pytest.warns(OpenLoopModeWarning, match=r"pole\(s\) \[0\.995\] of the plant.*"
                                                 r"fault-free measurements N\^T y .*2 "
                                                 r"channel\(s\)\) do not see") as caught:
        sftc.UIODesignProblem(sys_, Fs=Fs).solve()
    assert caught[0].filename == __file__
    with warnings.catch_warnings():  # the sensor of x_1 healthy instead: seen, no warning
        warnings.simplefilter("error", OpenLoopModeWarning)
        sftc.design_uio(sys_, Fs=[[1.0], [0.0], [0.0]])
    # the remedy the message names: a region that excludes the mode refuses the request
    with pytest.raises(sftc.UIOExistenceError, match="0.995"):
        sftc.design_uio(sys_, Fs=Fs, region=sftc.Disk(0.0, SLOW_MODE_RADIUS))


def test_observer_from_gain_warns_once_with_its_own_class():
    # the paper's printed gain (uncertified by design): CertificateWarning only
    A = [[1, 0.001, 0], [0, 0.9998, 0.0005], [0, -0.2911, 0.2311]]
    sys_ = ct.ss(A, [[0.02], [0], [0]], [[1, 0, 0]], 0, dt=1e-3)
    L1 = [[-625.19], [-0.093052], [0.092219], [625.09]]
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        sftc.observer_from_gain(sys_, L1, region=sftc.Disk(0.1, 0.01))
    assert [w.category for w in rec] == [CertificateWarning]
