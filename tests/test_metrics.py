"""Tests for sftc.metrics: (59)-(61) on hand-made arrays, the Table 2 back-out, detection."""

import math

import numpy as np
import pytest

from sftc import metrics as M
from sftc.casestudy.scenario import PAPER_WINDOWS, Scenario, paper_fault


def test_e_ck_eq59():
    np.testing.assert_allclose(M.e_ck([1.0, 2.0, 3.0], [0.5, 2.5, 3.0]), [0.5, -0.5, 0.0])
    batch = M.e_ck([1.0, 2.0], [[1.0, 1.0], [0.0, 3.0]])  # one reference, two runs
    np.testing.assert_allclose(batch, [[0.0, 1.0], [1.0, -1.0]])


def test_e_ckmax_literal_eq60():
    y_r = [1.0, 2.0, 1.0]
    assert M.e_ckmax_literal(y_r, [1.0, 1.8, 1.0]) == pytest.approx(0.2)
    # a response that reaches the peak once scores 0 however bad elsewhere
    assert M.e_ckmax_literal(y_r, [-5.0, 2.0, -5.0]) == pytest.approx(0.0)
    # overshoot: negative
    assert M.e_ckmax_literal(y_r, [2.3, 1.0, 1.0]) == pytest.approx(-0.3)
    out = M.e_ckmax_literal(y_r, [[1.0, 1.8, 1.0], [2.3, 1.0, 1.0]])
    assert out.shape == (2,)
    np.testing.assert_allclose(out, [0.2, -0.3])


def test_e_smax_and_performance_eq61():
    assert M.e_smax([0.0, 1.75, -0.5]) == pytest.approx(2.25)
    np.testing.assert_allclose(M.e_smax([[0.0, 1.0], [2.0, -2.0]]), [1.0, 4.0])
    assert M.performance(0.35, 1.75) == pytest.approx(80.0)
    assert M.performance(2.0, 1.0) == pytest.approx(-100.0)
    np.testing.assert_allclose(M.performance([0.0, 0.5], [1.0, 1.0]), [100.0, 50.0])
    with pytest.raises(ValueError, match="e_smax must be positive"):
        M.performance(0.1, 0.0)
    with pytest.raises(ValueError, match="e_ckmax must be finite"):
        M.performance(np.nan, 1.0)


def _printed(table, column):
    return np.array(table[column]["e_ckmax"]), np.array(table[column]["performance"])


def test_table2_backout_does_not_follow_eq61():
    """Verify NOTES 2.5 on the printed Table 2 (and Table 3)."""
    implied = {}
    for name, table in (("t2", M.PAPER_TABLE2), ("t3", M.PAPER_TABLE3)):
        for column in ("without_sftc", "with_sftc"):
            e, p = _printed(table, column)
            implied[name, column] = M.implied_e_smax(e, p)  # e / (1 - p/100)
    # the numbers quoted in performance()'s docstring
    np.testing.assert_allclose(implied["t2", "without_sftc"], [1.505, 0.933, 1.654, 1.000], atol=6e-4)
    np.testing.assert_allclose(implied["t2", "with_sftc"], [1.000, 1.000, 1.115, 0.995], atol=6e-4)
    np.testing.assert_allclose(implied["t3", "without_sftc"], [1.500, 1.000, 1.531, 1.000], atol=6e-4)
    np.testing.assert_allclose(implied["t3", "with_sftc"], [1.500, 1.000, 1.403, 1.000], atol=6e-4)
    # inside Table 2 the implied e_smax varies between 0.93 and 1.51 (rows other than
    # [0.2, 9]); 1.65 counting that row
    rows = [0, 1, 3]
    t2 = np.concatenate([implied["t2", c][rows] for c in ("without_sftc", "with_sftc")])
    assert 0.93 < t2.min() < 0.94 and 1.50 < t2.max() < 1.51
    t2_all = np.concatenate([implied["t2", c] for c in ("without_sftc", "with_sftc")])
    assert 1.65 < t2_all.max() < 1.66

    # whereas (58) gives 1.75 .. 3.81 on the same windows
    t = Scenario().timepts
    for gap, expected in (
        ("zero", [1.75, 3.4449, 3.8099, 2.0898]),
        ("hold", [1.75, 3.4474, 3.8125, 2.0898]),
        ("interp", [1.75, 3.4474, 3.8125, 2.0898]),
    ):
        s = paper_fault(t, gap)
        from58 = [M.e_smax(s[M.window_mask(t, a, b)]) for a, b in PAPER_WINDOWS]
        np.testing.assert_allclose(from58, expected, atol=1e-4)
        assert min(from58) > t2_all.max()  # no row is consistent with (58)

    # (61) with (58)'s e_smax would give quite different percentages, e.g. row 1:
    assert M.performance(1.194, 1.75) == pytest.approx(31.77, abs=0.01)  # printed 20.67


def test_table_middle_row_is_mean_of_the_two_above():
    for table in (M.PAPER_TABLE2, M.PAPER_TABLE3):
        for column, tol in (("without_sftc", 0.0051), ("with_sftc", 0.026)):
            e, p = _printed(table, column)
            assert p[2] == pytest.approx((p[0] + p[1]) / 2, abs=tol)
            assert e[2] == max(e[0], e[1])  # e_ckmax of [0.2, 9] = max of the two
    # exact (to print rounding) without SFTC, 0.025 below the mean with SFTC
    assert (98.06 + 98.51) / 2 - 98.26 == pytest.approx(0.025)
    assert (73.60 + 69.97) / 2 - 71.76 == pytest.approx(0.025)


def test_max_abs_and_rms_error():
    assert M.max_abs_error([1.0, 2.0, 3.0], [1.0, 2.5, 2.0]) == pytest.approx(1.0)
    assert M.rms_error([0.0, 0.0], [3.0, -4.0]) == pytest.approx(math.sqrt(12.5))
    a = np.zeros((2, 3))
    b = np.array([[1.0, 1.0, 1.0], [0.0, 0.0, 3.0]])
    np.testing.assert_allclose(M.max_abs_error(a, b), [1.0, 3.0])
    np.testing.assert_allclose(M.rms_error(np.zeros(3), b), [1.0, math.sqrt(3.0)])
    assert isinstance(M.rms_error([1.0], [2.0]), float)


def test_shape_errors():
    with pytest.raises(ValueError, match=r"b must have 3 samples.*found shape \(2,\)"):
        M.max_abs_error(np.zeros(3), np.zeros(2))
    with pytest.raises(ValueError, match="same number of runs"):
        M.rms_error(np.zeros((2, 3)), np.zeros((3, 3)))
    with pytest.raises(ValueError, match="a must be finite"):
        M.rms_error([np.nan, 0.0], [0.0, 0.0])
    with pytest.raises(ValueError, match=r"shape \(T,\) or \(N, T\)"):
        M.e_smax(np.zeros((2, 2, 2)))
    with pytest.raises(TypeError, match="y_r must be an array of numbers"):
        M.e_ck(object(), [1.0])


def test_window_mask_is_closed_with_tolerance():
    t = np.arange(6) * 0.1
    assert M.window_mask(t, 0.2, 0.4).tolist() == [False, False, True, True, True, False]
    assert M.window_mask(t, 0.3).tolist() == [False, False, False, True, True, True]
    grid = np.arange(0, 1, 0.1)  # grid[6] = 0.6000000000000001 > 0.6
    assert grid[6] > 0.6
    mask = M.window_mask(grid, 0.3, 0.6)
    assert mask.tolist() == [False] * 3 + [True] * 4 + [False] * 3
    # the paper's adjacent windows share the sample at 5 s
    paper = Scenario().timepts
    assert M.window_mask(paper, 0.2, 5.0).sum() == 4801
    assert (M.window_mask(paper, 0.2, 5.0) & M.window_mask(paper, 5.0, 9.0)).sum() == 1
    with pytest.raises(ValueError, match="t1 must be >= t0"):
        M.window_mask(t, 0.4, 0.2)
    with pytest.raises(ValueError, match="contains no sample"):
        M.window_mask(t, 0.21, 0.29)


def test_window_metrics_hand_made():
    t = np.arange(11) * 0.1
    y_r = np.ones(11)
    x = 0.9 * y_r
    y_ck = np.where(t >= 0.5, 0.8, 0.9)
    s = np.where(t >= 0.5, 0.5, 0.0)
    s_hat = 0.8 * s
    rows = M.window_metrics(t, y_r, x, y_ck, s, s_hat, windows=[(0.0, 1.0), (0.0, 0.4)])
    assert [set(r) for r in rows] == [
        {"t0", "t1", "e_ckmax", "performance", "max_abs_error", "rms_error",
         "fault_max_error", "fault_rmse"}
    ] * 2
    w, early = rows
    assert (w["t0"], w["t1"]) == (0.0, 1.0)
    assert w["e_ckmax"] == pytest.approx(0.1)  # max y_r 1 - max y_ck 0.9
    assert w["performance"] == pytest.approx((1 - 0.1 / 0.5) * 100)
    assert w["max_abs_error"] == pytest.approx(0.1) and w["rms_error"] == pytest.approx(0.1)
    assert w["fault_max_error"] == pytest.approx(0.1)
    assert w["fault_rmse"] == pytest.approx(math.sqrt(6 * 0.01 / 11))
    assert math.isnan(early["performance"])  # s constant (0) on [0, 0.4]
    no_obs = M.window_metrics(t, y_r, x, y_ck, s, windows=[(0.0, 1.0)])[0]
    assert math.isnan(no_obs["fault_max_error"]) and math.isnan(no_obs["fault_rmse"])


def test_window_metrics_batch_and_defaults():
    sc = Scenario()
    t, y_r, s = sc.timepts, sc.reference(), sc.fault()
    x = np.stack([y_r, y_r - 0.1])
    rows = M.window_metrics(t, y_r, x, x + s, s)
    assert [(r["t0"], r["t1"]) for r in rows] == PAPER_WINDOWS
    assert rows[0]["max_abs_error"].shape == (2,)
    np.testing.assert_allclose(rows[0]["max_abs_error"], [0.0, 0.1], atol=1e-12)
    with pytest.raises(ValueError, match="same N"):
        M.window_metrics(t, y_r, x, np.zeros((3, t.size)), s)
    with pytest.raises(TypeError, match="windows must be a list"):
        M.window_metrics(t, y_r, x, x, s, windows=[1.0])


def test_fault_rejection():
    t = np.arange(5.0)
    s = np.array([0.0, 1.0, 1.0, 0.0, 0.0])
    assert M.fault_rejection(t, -0.1 * s, np.zeros(5), s, t0=0.0) == pytest.approx(0.1)
    assert M.fault_rejection(t, s, np.zeros(5), s, t0=0.0) == pytest.approx(1.0)
    batch = M.fault_rejection(t, np.stack([s, 0 * s]), np.zeros(5), s, t0=0.0)
    np.testing.assert_allclose(batch, [1.0, 0.0])
    # window [3, 4]: s is zero there
    with pytest.raises(ValueError, match="s must not be identically zero"):
        M.fault_rejection(t, s, np.zeros(5), s, t0=3.0)


def test_tracking_rms_and_max():
    t = np.arange(4.0)
    x = [1.0, 3.0, 0.0, 0.5]
    assert M.tracking_max(t, np.ones(4), x) == pytest.approx(2.0)
    assert M.tracking_max(t, np.ones(4), x, t0=2.0) == pytest.approx(1.0)
    assert M.tracking_rms(t, np.ones(4), x, t0=2.0, t1=3.0) == pytest.approx(math.sqrt(1.25 / 2))


def test_detection_delay():
    t = np.arange(6) * 0.5
    assert M.detection_delay(t, [1, 0, 0, 0, 1, 1], onset=1.0) == pytest.approx(1.0)
    assert M.detection_delay(t, [0, 0, 1, 0, 0, 0], onset=1.0) == 0.0  # at the onset
    assert M.detection_delay(t, [0, 0, 0, 1, 0, 0], onset=1.2) == pytest.approx(0.3)
    assert math.isnan(M.detection_delay(t, [1, 1, 0, 0, 0, 0], onset=1.0))  # only early
    batch = M.detection_delay(t, np.array([[0, 0, 0, 0, 0, 1], [0, 0, 0, 0, 0, 0]], bool), 1.0)
    assert batch[0] == pytest.approx(1.5) and math.isnan(batch[1])
    with pytest.raises(ValueError, match="alarm must be boolean"):
        M.detection_delay(t, [0, 2, 0, 0, 0, 0], 1.0)
    with pytest.raises(ValueError, match=r"alarm must have shape.*T = 6"):
        M.detection_delay(t, [0, 1], 1.0)


def test_false_alarm_rate():
    t = np.arange(10.0)
    alarm = [1, 0, 0, 0, 1, 1, 1, 0, 0, 0]
    # fault on samples 4, 5, 6; 7 fault-free samples, one alarm among them
    assert M.false_alarm_rate(t, alarm, [(4.0, 7.0)]) == pytest.approx(1 / 7)
    assert M.false_alarm_rate(t, alarm, []) == pytest.approx(4 / 10)
    # grace of 1.5 s after t_off excludes samples 7 and 8 too (no alarm there)
    assert M.false_alarm_rate(t, alarm, [(4.0, 7.0)], grace=1.5) == pytest.approx(1 / 5)
    late = [0, 0, 0, 0, 1, 1, 1, 1, 0, 0]
    assert M.false_alarm_rate(t, late, [(4.0, 7.0)]) == pytest.approx(1 / 7)
    assert M.false_alarm_rate(t, late, [(4.0, 7.0)], grace=1.0) == pytest.approx(0.0)
    batch = M.false_alarm_rate(t, np.stack([alarm, late]), [(4.0, 7.0)])
    np.testing.assert_allclose(batch, [1 / 7, 1 / 7])
    assert math.isnan(M.false_alarm_rate(t, alarm, [(0.0, math.inf)]))
    with pytest.raises(ValueError, match="t_off > t_on"):
        M.false_alarm_rate(t, alarm, [(5.0, 4.0)])
    with pytest.raises(ValueError, match="grace must be non-negative"):
        M.false_alarm_rate(t, alarm, [], grace=-1.0)


def test_missed_detection():
    t = np.arange(10.0)
    intervals = [(2.0, 4.0), (6.0, 8.0)]
    assert M.missed_detection(t, [0, 0, 1, 0, 0, 0, 0, 0, 0, 0], intervals) is True
    assert M.missed_detection(t, [0, 0, 0, 1, 0, 0, 0, 1, 0, 0], intervals) is False
    # an alarm at t_off (= 4) is outside [2, 4)
    assert M.missed_detection(t, [0, 0, 0, 0, 1, 0, 1, 0, 0, 0], intervals) is True
    assert M.missed_detection(t, np.zeros(10), []) is False
    # intervals beyond the record are ignored
    assert M.missed_detection(t, [0, 0, 1, 0, 0, 0, 0, 0, 0, 0], [(2.0, 4.0), (20.0, 30.0)]) is False
    batch = M.missed_detection(t, np.array([[0, 0, 1, 0, 0, 0, 1, 0, 0, 0], [0] * 10]), intervals)
    assert batch.tolist() == [False, True]
    with pytest.raises(TypeError, match="intervals must be a list of"):
        M.missed_detection(t, np.zeros(10), [3.0])


def test_bad_scalars_and_lists_are_refused_naming_the_argument():
    t = np.arange(0, 1.0001, 0.01)
    y = np.sin(t)
    s = np.where(t > 0.3, 1.0, 0.0)
    alarm = t > 0.5
    # were numpy's "could not convert string to float" / "could not be broadcast"
    with pytest.raises(TypeError, match="e_ckmax must be a number or an array of numbers; "
                                        "found str"):
        M.performance("a", 1.0)
    with pytest.raises(TypeError, match="perf must be a number or an array of numbers"):
        M.implied_e_smax(1.0, "a")
    with pytest.raises(ValueError, match=r"e_ckmax and e_smax must have broadcastable "
                                         r"shapes; found \(2,\) and \(3,\)"):
        M.performance([1.0, 2.0], [1.0, 2.0, 3.0])
    # were silent NaN / -0.0
    with pytest.raises(ValueError, match="e_ckmax must be finite"):
        M.implied_e_smax(math.nan, 10.0)
    with pytest.raises(ValueError, match="perf must be finite"):
        M.implied_e_smax(1.0, math.inf)
    # were "'NoneType' object is not iterable"
    with pytest.raises(TypeError, match="intervals must be a list of .* found NoneType"):
        M.false_alarm_rate(t, alarm, None)
    with pytest.raises(TypeError, match="intervals must be a list of .* found int"):
        M.missed_detection(t, alarm, 5)
    with pytest.raises(TypeError, match="windows must be a list of .* found int"):
        M.window_metrics(t, y, y, y, s, windows=5)
