"""The numpy closed loop's per-sample estimator operations (sftc._numpy_loop)."""

from types import SimpleNamespace

import numpy as np
import pytest

from sftc._numpy_loop import Estimator
from sftc.detection import SensorFaultCompensator


@pytest.mark.parametrize("q, residual, hold", [(1, "fault", 0), (2, "fault", 0),
                                               (1, "paper", 3), (2, "paper", 2)])
def test_bound_sample_is_the_compensators_arithmetic(q, residual, hold):
    # Estimator.bound() binds once what SensorFaultCompensator's methods look up per
    # call (and for q = 1 forms F_s s_hat as a broadcast product: one product per entry,
    # one rounding, as the matmul): bitwise the numbers of those methods, on a linear
    # observer of random matrices, with the operating point, the sftc mask and hold
    rng = np.random.default_rng(10 * q + hold)
    N, n, p = 7, 3, 3
    Fs, C = rng.normal(size=(p, q)), rng.normal(size=(p, n))
    H = 0.2 * rng.normal(size=(n + q, p))  # small estimates: r about y, alarms mixed
    observer = SimpleNamespace(Fs=Fs, plant_C=C, ninputs=1,
                               batch_correct=lambda Z, y: Z + y @ H.T,
                               batch_advance=lambda Z, xhat, y, u: Z)
    loop = SimpleNamespace(plant=object(), X=np.zeros((N, n)), p=p, m_plant=1,
                           law=SimpleNamespace(controls=(0,)), y_op=rng.normal(size=p),
                           u_op=0.3, sftc_mask=np.arange(N) % 3 != 0, N=N, exo=())
    est = Estimator(observer, loop, threshold=1.5, residual=residual, compiled=False,
                    hold=hold)
    sample, obs_u, advance, nm = est.bound()
    assert nm == n and advance is observer.batch_advance
    comp = SensorFaultCompensator(Fs, C, threshold=1.5, residual=residual, hold=hold)
    left = left_ref = None
    alarms = []
    for k in range(8):
        y, Z = rng.normal(size=(N, p)), 0.2 * rng.normal(size=(N, n + q))
        y_obs, xhat, r, raw, alarm, yc, left = sample(y, Z, k, left)
        y_ref = y - loop.y_op
        xhat_ref = observer.batch_correct(Z, y_ref)
        r_ref = comp.residual(y_ref, xhat_ref)
        raw_ref = comp.alarm(r_ref)
        on, left_ref = comp.switch(raw_ref, left_ref) if hold else (raw_ref, None)
        alarm_ref = on & loop.sftc_mask
        pairs = ((y_obs, y_ref), (xhat, xhat_ref), (r, r_ref), (raw, raw_ref),
                 (alarm, alarm_ref), (yc, comp.compensate(y, xhat_ref, alarm_ref)))
        for got, want in pairs:
            np.testing.assert_array_equal(got, want)
        if hold:
            np.testing.assert_array_equal(left, left_ref)
        alarms.append(raw)
    assert 0 < np.mean(alarms) < 1  # both branches of the switch were taken
    u = rng.normal(size=N)
    np.testing.assert_array_equal(obs_u(u, 0), (u - 0.3)[:, None])
