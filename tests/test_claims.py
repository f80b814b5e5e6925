"""The README's statistical claims on the dual-sensor configuration, by Monte Carlo over
10 seeds (0-9) on short records (1.5 s instead of the campaign's 4 s, so that the test
stays cheap): the certified UIO has no false alarm and no missed detection, and the EKF's
fault estimate is worse than the UIO's on a bias fault (README, from the default
campaign: the UIO wins on bias by 1.1x; asserted here as a mean fault RMSE above 1.09x
the UIO's, 1.1 at the README's precision, and worse on at least 8 of the 10 seeds)."""

import numpy as np
import pytest

import sftc.campaign as cp

SEEDS = 10


@pytest.fixture(scope="module")
def runs():
    c = cp.Campaign(configs=("dual-sensor",), estimators=("uio", "ekf"), faults=("bias",),
                    seeds=SEEDS, t_final=1.5)
    rows = list(cp.run_campaign(c, progress=False))
    assert len(rows) == 2 * SEEDS and all(r["status"] == "ok" for r in rows)
    return rows


def _by(rows, est, key):
    return np.array([r[key] for r in rows if r["estimator"] == est], dtype=float)


def test_dual_sensor_uio_no_false_alarms_no_misses(runs):
    assert np.all(_by(runs, "uio", "false_alarm_rate") == 0.0)
    assert not np.any(_by(runs, "uio", "missed_detection"))


def test_ekf_worse_than_uio_on_bias(runs):
    uio, ekf = _by(runs, "uio", "fault_rmse"), _by(runs, "ekf", "fault_rmse")
    assert np.all(np.isfinite(uio)) and np.all(np.isfinite(ekf))
    assert ekf.mean() > 1.09 * uio.mean()
    assert np.sum(ekf > uio) >= 8  # per seed, not only on average
