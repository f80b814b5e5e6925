"""The false-alarm counts of campaign runs and the pooled rates with Clopper-Pearson
intervals of the summaries and tables (issue 24, item 4)."""

import csv
import math

import numpy as np
import pytest

from sftc import campaign as cp
from sftc import metrics as M


def _grid_bounds(t):
    """``(wmin / wmax, wmax / wmin)`` of the durations false_alarm_rate weighs samples by.

    rate = sum_A w / sum_F w over the k alarmed fault-free samples A of the n fault-free
    samples F, so ``k/n * wmin/wmax <= rate <= k/n * wmax/wmin``: the bound on how far
    the time-weighted rate may be from the count ratio on this grid (on a uniform grid
    only the rounding of ``k dt`` separates them).
    """
    w = np.diff(t)
    return w.min() / w.max(), w.max() / w.min()


def _assert_rate_is_the_counts(t, rate, k, n):
    assert isinstance(k, int) and isinstance(n, int) and 0 <= k <= n
    lo, hi = _grid_bounds(t)
    assert k / n * lo <= rate <= k / n * hi, (rate, k, n)


# --------------------------------------------------------------------- metrics level
def test_counts_are_the_samples_of_the_rate_on_a_non_uniform_grid():
    t = np.array([0.0, 1.0, 1.5, 3.0, 3.5, 4.0, 6.0, 7.0])
    alarm = np.array([1, 0, 1, 1, 0, 1, 1, 0], bool)
    # fault [1.2, 3.0) and a grace of 0.6: samples 1.5 (fault) and 3.0, 3.5 (grace) out
    k, n = M.false_alarm_counts(t, alarm, [(1.2, 3.0)], grace=0.6)
    assert (k, n) == (3, 5)  # free: 0, 1, 4, 6, 7 -> alarms at 0, 4, 6
    # durations 1, 0.5 (4 -> 6 is 2), 1, 1 (the last repeats the previous step)
    w = {0.0: 1.0, 1.0: 0.5, 4.0: 2.0, 6.0: 1.0, 7.0: 1.0}
    expected = (w[0.0] + w[4.0] + w[6.0]) / sum(w.values())
    assert M.false_alarm_rate(t, alarm, [(1.2, 3.0)], grace=0.6) == pytest.approx(expected)
    batch_k, batch_n = M.false_alarm_counts(t, np.stack([alarm, ~alarm]), [(1.2, 3.0)],
                                            grace=0.6)
    assert batch_k.tolist() == [3, 2] and batch_n == 5


def test_counts_without_fault_free_samples_and_bad_input():
    t = np.arange(5.0)
    assert M.false_alarm_counts(t, np.ones(5, bool), [(0.0, math.inf)]) == (0, 0)
    assert math.isnan(M.false_alarm_rate(t, np.ones(5, bool), [(0.0, math.inf)]))
    with pytest.raises(ValueError, match="alarm must have shape"):
        M.false_alarm_counts(t, np.ones(4, bool), [])
    with pytest.raises(ValueError, match="grace"):
        M.false_alarm_counts(t, np.ones(5, bool), [], grace=-1.0)


# --------------------------------------------------------------------- runs
def _independent_counts(t, alarm, intervals, grace, t_start=-math.inf):
    """Fault-free samples counted from scratch: not in any [t_on, t_off + grace),
    at or after t_start (the random interval ends make ties with the grid improbable,
    so no tolerance is needed)."""
    free = t >= t_start
    for t_on, t_off in intervals:
        free &= ~((t >= t_on) & (t < t_off + grace))
    return int(np.count_nonzero(alarm & free)), int(np.count_nonzero(free))


def test_run_counts_match_the_rate_and_an_independent_count():
    # a low threshold so that the EKF raises false alarms (k > 0) in some runs
    c = cp.Campaign(configs=("paper",), estimators=("ekf", "none"), faults=("bias",),
                    seeds=3, t_final=0.5, threshold=0.005)
    seen_alarms = False
    for s in c.seeds:
        out = cp.simulate_run(c, "paper", "ekf", "bias", s)
        m, t = out["metrics"], out["timepts"]
        k, n = m["false_alarm_samples"], m["fault_free_samples"]
        _assert_rate_is_the_counts(t, m["false_alarm_rate"], k, n)
        assert (k, n) == _independent_counts(t, out["signals"].alarm[0],
                                             out["fault"].intervals, c.grace)
        seen_alarms |= k > 0
    assert seen_alarms  # else the test would not see a wrong k
    none = cp.simulate_run(c, "paper", "none", "bias", 0)["metrics"]
    assert math.isnan(none["false_alarm_rate"])
    assert all(math.isnan(none[f]) for f in cp.COUNT_FIELDS)
    assert set(cp.COUNT_FIELDS) <= set(cp.RESULT_FIELDS)


def test_isolation_run_counts_exclude_the_burn_in():
    from sftc.campaign._evaluate import BANK_BURN_IN

    c = cp.Campaign(configs=("triplex",), estimators=("uio-bank",),
                    faults=("intermittent",), seeds=1, t_final=1.0)
    out = cp.simulate_run(c, "triplex", "uio-bank", "intermittent", 0)
    m, t = out["metrics"], out["timepts"]
    k, n = m["false_alarm_samples"], m["fault_free_samples"]
    _assert_rate_is_the_counts(t, m["false_alarm_rate"], k, n)
    assert (k, n) == _independent_counts(t, out["alarm"], out["fault"].intervals, c.grace,
                                         t_start=t[0] + BANK_BURN_IN - 1e-9)
    assert n < np.count_nonzero(t >= t[0] + BANK_BURN_IN - 1e-9)  # the faults are out


# --------------------------------------------------------------------- summaries
@pytest.fixture(scope="module")
def results():
    c = cp.Campaign(configs=("paper",), estimators=("ekf", "uio", "none"),
                    faults=("bias", "intermittent"), seeds=4, t_final=0.5, threshold=0.005)
    return cp.run_campaign(c, progress=False)


def _exact_ci(k, n):
    """The Clopper-Pearson interval by scipy's binomtest (an implementation other than
    sftc.metrics.clopper_pearson's; both are beta quantiles, equal to ~1e-12)."""
    from scipy.stats import binomtest

    ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="exact")
    return ci.low, ci.high


def test_pooled_rate_and_interval_are_those_of_the_summed_counts(results):
    rows = results.summary()
    for s in rows:
        runs = [r for r in results if (r["config"], r["estimator"], r["fault"])
                == (s["config"], s["estimator"], s["fault"]) and r["status"] == "ok"]
        if s["estimator"] == "none":
            assert math.isnan(s["false_alarm_pooled"]) and s["false_alarm_rate"]["n"] == 0
            continue
        k = sum(r["false_alarm_samples"] for r in runs)
        n = sum(r["fault_free_samples"] for r in runs)
        assert (s["false_alarm_samples"], s["fault_free_samples"]) == (k, n)
        assert s["false_alarm_pooled"] == k / n
        assert s["false_alarm_ci"] == pytest.approx(_exact_ci(k, n), rel=1e-9, abs=1e-12)
        # the mean over runs is still there (scripts read it)
        assert s["false_alarm_rate"]["mean"] == pytest.approx(
            np.mean([r["false_alarm_rate"] for r in runs]), rel=1e-12)
    assert any(0 < s["false_alarm_pooled"] < 1 for s in rows)  # an interval with both ends


def test_tables_show_the_pooled_rate_and_its_interval(results):
    rows = results.summary()
    table = cp.markdown_table(rows)
    for s in rows:
        if s["estimator"] == "none":
            continue
        lo, hi = s["false_alarm_ci"]
        cell = next(line.split(" | ")[8] for line in table.splitlines()
                    if line.startswith(f"| {s['config']} | {s['fault']} | {s['estimator']} |"))
        rate, ci = cell.split(" [")
        assert float(rate) == pytest.approx(100 * s["false_alarm_pooled"], abs=5e-4)
        plo, phi = (float(v) for v in ci.rstrip("]").split(", "))
        # printed outwards: the printed interval contains the computed one, by < 1e-3 %
        assert plo <= 100 * lo <= plo + 1e-3 + 1e-12
        assert phi - 1e-3 - 1e-12 <= 100 * hi <= phi


def test_isolation_table_shows_the_interval():
    c = cp.Campaign(configs=("triplex",), estimators=("uio-bank",), faults=("bias",),
                    seeds=2, t_final=1.0)
    res = cp.run_campaign(c, progress=False)
    s = res.summary()[0]
    k = sum(r["false_alarm_samples"] for r in res)
    n = sum(r["fault_free_samples"] for r in res)
    assert s["false_alarm_ci"] == pytest.approx(_exact_ci(k, n), rel=1e-9, abs=1e-12)
    cell = cp.isolation_table([s]).splitlines()[2].split(" | ")[7]
    assert cell.startswith(f"{100 * k / n:.3f} [") and "±" not in cell


def _old_rows(results):
    """The results as written before the counts existed."""
    return [{f: v for f, v in r.items() if f not in cp.COUNT_FIELDS} for r in results]


def test_old_rows_without_counts_report_no_interval(results, tmp_path):
    old = _old_rows(results)
    rows = cp.summarize(old)
    ekf = next(s for s in rows if s["estimator"] == "ekf")
    assert math.isnan(ekf["false_alarm_pooled"])
    assert all(math.isnan(v) for v in ekf["false_alarm_ci"])
    assert ekf["false_alarm_rate"]["n"] == 4  # the mean over runs is still given
    table = cp.markdown_table(rows)
    body = table.splitlines()[2:]  # (the header has units in brackets)
    assert any("(no CI)" in line for line in body) and not any(" [" in line for line in body)
    # an old CSV (no count columns) reads and reports the same
    path = tmp_path / "old.csv"
    fields = [f for f in cp.RESULT_FIELDS if f not in cp.COUNT_FIELDS]
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=fields, extrasaction="ignore")
        w.writeheader()
        w.writerows(old)
    assert cp.markdown_table(cp.summarize(cp.read_csv(path))) == table
    # one run without counts among runs with them: no interval rather than a partial pool
    mixed = list(results)
    i = next(i for i, r in enumerate(mixed) if r["estimator"] == "ekf")
    mixed[i] = old[i]
    assert math.isnan(next(s for s in cp.summarize(mixed)
                           if (s["estimator"], s["fault"]) == (mixed[i]["estimator"],
                                                               mixed[i]["fault"]))
                      ["false_alarm_pooled"])


def test_counts_survive_csv_and_results_files(results, tmp_path):
    from sftc.results import open_results, read_results

    back = cp.read_csv(results.to_csv(tmp_path / "runs.csv"))
    assert cp.markdown_table(cp.summarize(back)) == results.markdown()
    path = str(tmp_path / "runs.jsonl")
    with open_results(path, results.campaign) as w:
        w.append(list(results))
    for name, rows in (("csv", back), ("jsonl", read_results(path)[1])):
        assert len(rows) == len(results), name
        for a, b in zip(results, rows):
            for f in cp.COUNT_FIELDS:
                if math.isnan(a[f]):
                    assert math.isnan(b[f]), (name, f)
                else:
                    assert b[f] == a[f] and isinstance(b[f], int), (name, f, b[f])


def _coverage(rng, p, n, burst, reps):
    """Share of ``reps`` records of ``n`` samples whose 95 % Clopper-Pearson interval of
    the alarm share holds the true share ``p``; alarms come in bursts of ``burst``
    samples starting at rate ``p / burst`` (``burst=1``: independent samples)."""
    hits = 0
    for _ in range(reps):
        starts = np.flatnonzero(rng.random(n) < p / burst)
        alarm = np.zeros(n + burst, bool)
        for j in range(burst):
            alarm[starts + j] = True
        k = int(np.count_nonzero(alarm[:n]))
        lo, hi = M.clopper_pearson(k, n)
        # the bursts overlap rarely (p / burst * burst << 1): the share is p within 1 %
        hits += lo <= p <= hi
    return hits / reps


def test_the_interval_is_optimistic_for_clustered_alarms():
    # the documented limitation, by Monte Carlo (seed 0, 400 records of 20 000 samples
    # at a 0.1 % alarm share), each coverage against its exact value; 3 standard errors
    # of a share over 400 records (sqrt(c (1 - c) / 400) <= 0.025) as tolerance.
    # Independent samples: the coverage of the exact interval, sum over the k it
    # covers of Binomial(20 000, 1e-3) probabilities, is >= 95 %.
    from scipy.stats import binom, poisson

    rng = np.random.default_rng(0)
    n, p = 20_000, 1e-3
    exact = sum(binom.pmf(k, n, p) for k in range(200)
                if M.clopper_pearson(k, n)[0] <= p <= M.clopper_pearson(k, n)[1])
    assert exact >= 0.95
    independent = _coverage(rng, p, n, 1, 400)
    assert abs(independent - exact) <= 3 * math.sqrt(exact * (1 - exact) / 400)
    # bursts of 10: k = 10 m with m ~ Poisson(2) bursts, and the interval holds the 20
    # alarmed samples of the true share only for k = 20 (k = 10, 30 are excluded), so
    # the coverage is P(m = 2) = 2 exp(-2) = 0.27: the interval is far too narrow
    bursts = [k for k in range(0, 200, 10)
              if M.clopper_pearson(k, n)[0] <= p <= M.clopper_pearson(k, n)[1]]
    assert bursts == [20]
    clustered = _coverage(rng, p, n, 10, 400)
    expected = poisson.pmf(2, n * p / 10)
    assert abs(clustered - expected) <= 3 * math.sqrt(expected * (1 - expected) / 400)
    assert clustered < 0.5  # the claim of the docs, with a wide margin
