"""Campaigns on the triplex configuration with the UIO bank (issue 11 item 5).

Each test states its seeds and lengths; the statistical check (false-alarm rate against
its target) is a Monte Carlo over 6 seeds x 4-s fault-free runs.
"""

import math

import numpy as np
import pytest

from sftc.benchmark import bank_roc
from sftc.campaign import (Campaign, FaultSpec, bank_records, faulty_sensor,
                           isolation_run_metrics, isolation_table, run_campaign,
                           simulate_run, summarize)
from sftc.faults import FaultSignal
from sftc.casestudy.triplex import FALSE_ALARM

# seeds whose faults land on each of the three sensors (faulty_sensor: 2, 1, 0)
SEEDS = (0, 1, 11)


def no_fault(timepts, seed):
    """A fault-free run: zero fault, no interval."""
    return FaultSignal(np.zeros_like(timepts), [], kind="none")


@pytest.fixture(scope="module")
def bias_campaign():
    # a clear bias: the library default size (x U[0.5, 1.5]), over 100 noise std
    c = Campaign(configs=("triplex",), estimators=("uio-bank", "none"), faults=("bias",),
                 seeds=SEEDS, t_final=1.0)
    return c, run_campaign(c, progress=False)


def test_faulty_sensor_rule_covers_every_sensor():
    assert [faulty_sensor(s) for s in SEEDS] == [2, 1, 0]
    # the rule of sftc.casestudy.triplex.run_triplex
    assert faulty_sensor(3) == int(np.random.default_rng(3).integers(3))


def test_bank_isolates_a_clear_bias_on_every_seed(bias_campaign):
    c, res = bias_campaign
    bank = [r for r in res if r["estimator"] == "uio-bank"]
    assert [r["status"] for r in bank] == ["ok"] * len(SEEDS)
    assert [r["faulty_sensor"] for r in bank] == [2, 1, 0]
    for r in bank:
        assert r["isolated_correctly"] is True
        assert r["isolation_accuracy"] > 0.99
        assert 0.0 <= r["time_to_isolate"] < 0.01          # goal of triplex: 0.1 s
        assert r["detection_delay"] <= r["time_to_isolate"]
        assert r["missed_detection"] is False
        # the isolated hypothesis' estimate follows the fault on the faulty sensor
        # (bias of at least 0.5 x its default, i.e. >= 0.1 mm: a few % error)
        assert r["fault_rmse"] < 0.01
        assert r["false_alarm_target"] == FALSE_ALARM
    # the loop compensates: tracking far better than without estimator, same seeds
    none = {r["seed"]: r for r in res if r["estimator"] == "none"}
    for r in bank:
        assert r["tracking_rmse"] < 0.2 * none[r["seed"]]["tracking_rmse"]
        assert math.isnan(none[r["seed"]]["isolation_accuracy"])
        assert none[r["seed"]]["faulty_sensor"] == r["faulty_sensor"]
    s = [row for row in summarize(res) if row["estimator"] == "uio-bank"][0]
    assert s["isolated_correctly_rate"] == 1.0
    assert isolation_table(summarize(res)).count("| triplex |") == 1


def test_scored_against_the_true_faulty_sensor(bias_campaign):
    # the same run scored as if the fault were on another sensor: wrong isolation,
    # and the estimate's error is the fault on two sensors
    c, res = bias_campaign
    out = simulate_run(c, "triplex", "uio-bank", "bias", 0)
    right = [r for r in res if (r["estimator"], r["seed"]) == ("uio-bank", 0)][0]
    assert out["metrics"]["fault_rmse"] == pytest.approx(right["fault_rmse"], rel=1e-9)
    rec = (out["alarm"], out["isolated"], out["score"])
    wrong = isolation_run_metrics(out["timepts"], out["signals"], 0, out["fault"],
                                  out["true_fault"], 0, rec, grace=c.grace)
    s = out["true_fault"][0]
    assert wrong["isolated_correctly"] is False and wrong["isolation_accuracy"] == 0.0
    assert math.isnan(wrong["time_to_isolate"])
    assert wrong["fault_rmse"] > 0.9 * math.sqrt(2.0) * np.sqrt(np.mean(s ** 2))


def test_false_alarm_rate_near_target_on_fault_free_runs():
    # 6 seeds x 15-s fault-free runs of the physical plant with the paper's disturbance
    # and 2 um noise: 6 x 14 800 samples after the 0.2-s burn-in, ~89 alarms expected at
    # the target. The thresholds are calibrated on other runs of the physical plant
    # (sftc.casestudy.triplex.CALIBRATION_SEEDS): the target holds within [0.8, 1.25] x
    # or inside the pooled measurement's 95 % Clopper-Pearson interval (of the summary)
    c = Campaign(configs=("triplex",), estimators=("uio-bank",),
                 faults=(FaultSpec("none", no_fault),), seeds=6, t_final=15.0)
    res = run_campaign(c, progress=False)
    s = summarize(res)[0]
    assert s["fault_free_samples"] == sum(r["fault_free_samples"] for r in res)
    # 15 s at 1 ms after the 0.2-s burn-in, no fault interval: 14 801 samples per run
    # (both ends), give or take the burn-in edge sample
    assert abs(s["fault_free_samples"] - 6 * 14_801) <= 6
    rate, (lo, hi) = s["false_alarm_pooled"], s["false_alarm_ci"]
    assert 0.8 * FALSE_ALARM <= rate <= 1.25 * FALSE_ALARM or lo <= FALSE_ALARM <= hi, \
        (rate, (lo, hi))
    assert all(math.isnan(r["isolation_accuracy"]) for r in res)  # nothing to isolate


def test_roc_monotone_with_endpoints_and_the_configured_point(bias_campaign):
    c, res = bias_campaign
    rec = bank_records(c, "triplex", "bias")
    # the re-simulated runs are the results' runs
    bank = [r for r in res if r["estimator"] == "uio-bank"]
    for m, r in zip(rec["metrics"], bank):
        assert m["fault_rmse"] == pytest.approx(r["fault_rmse"], rel=1e-9)
    factors = np.geomspace(1e-6, 1e6, 121)
    curve = bank_roc(rec, factors=factors, grace=c.grace)
    fa, det = curve["false_alarm"], curve["detection"]
    assert np.all(np.diff(fa) <= 0) and np.all(np.diff(det) <= 0)
    assert (fa[0], det[0]) == (1.0, 1.0)
    assert (fa[-1], det[-1]) == (0.0, 0.0)
    # at c = 1, the configured test: every fault detected within 0.1 s, and the
    # false-alarm share is the one the results report (same samples, same alarms)
    fa1, det1 = curve["at_one"]
    assert det1 == 1.0
    pooled = np.average([r["false_alarm_rate"] for r in bank])
    assert fa1 == pytest.approx(pooled, rel=0.2, abs=2e-4)


def test_campaign_refuses_estimators_that_cannot_run_on_triplex():
    with pytest.raises(ValueError, match="'uio'.*faulty sensor is unknown|unknown.*'uio'"):
        Campaign(configs=("triplex",), estimators=("uio",), faults=("bias",), seeds=1)
    with pytest.raises(ValueError, match="uio-bank.*'paper'"):
        Campaign(configs=("paper",), estimators=("uio-bank",), faults=("bias",), seeds=1)


def test_summaries_of_rows_without_isolation_fields():
    # results written before the isolation fields existed
    rows = [{"config": "paper", "estimator": "uio", "fault": "bias", "status": "ok",
             "fault_rmse": 1.0, "missed_detection": False}]
    s = summarize(rows)[0]
    assert math.isnan(s["isolation_accuracy"]["mean"]) and s["isolation_accuracy"]["n"] == 0
    assert math.isnan(s["isolated_correctly_rate"])
    assert isolation_table([s]) == ""
