"""Summaries, tables and writers of campaign results; :class:`CampaignResults`.

Part of :mod:`sftc.campaign`, which re-exports the public names.
"""

import csv
import json
import math
import os

import numpy as np

from ._spec import COUNT_FIELDS, RESULT_FIELDS


def _finite(values):
    return [float(v) for v in values if v is not None and isinstance(v, (int, float, np.number))
            and not isinstance(v, bool) and math.isfinite(v)]


def _stats(values):
    v = _finite(values)
    if not v:
        return {"mean": math.nan, "std": math.nan, "n": 0}
    a = np.asarray(v)
    return {"mean": float(a.mean()), "std": float(a.std(ddof=1)) if a.size > 1 else 0.0,
            "n": int(a.size)}


def _count(v):
    """A sample count of a run as an int, None if absent or NaN (internal)."""
    v = _finite([v])
    return int(v[0]) if v else None


def pooled_false_alarms(results, level=0.95):
    """The false-alarm rate pooled over runs, with its Clopper-Pearson interval.

    Pools the samples the runs' ``false_alarm_rate`` is measured on
    (:data:`COUNT_FIELDS`): ``k = sum false_alarm_samples`` of
    ``n = sum fault_free_samples``, rate ``k / n`` and the exact binomial interval
    :func:`sftc.metrics.clopper_pearson` ``(k, n, level)``. Runs whose rate is NaN (no
    estimator, no fault-free sample) add nothing.

    Parameters
    ----------
    results : iterable of dict
        Successful runs (result dicts).
    level : float
        Confidence level of the interval.

    Returns
    -------
    dict
        ``false_alarm_samples`` k, ``fault_free_samples`` n, ``false_alarm_pooled``
        ``k / n`` and ``false_alarm_ci`` ``(lo, hi)``; all NaN when no run has a rate,
        or when some run with a rate has no counts (a results file written before
        they were recorded): then no interval is available.

    Notes
    -----
    The binomial interval treats the samples as independent trials. Alarms cluster
    in time (a residual that crosses its threshold stays above it for a while; a
    windowed or sequential test such as the bank's chi2 or CUSUM test carries its
    statistic over samples), so the effective number of trials is smaller than ``n``
    and the interval is optimistic: too narrow for such tests.

    Examples
    --------
    >>> runs = [{"false_alarm_rate": 2 / 1000, "false_alarm_samples": 2,
    ...          "fault_free_samples": 1000},
    ...         {"false_alarm_rate": 0.0, "false_alarm_samples": 0,
    ...          "fault_free_samples": 1000}]
    >>> p = pooled_false_alarms(runs)
    >>> p["false_alarm_pooled"], p["fault_free_samples"]
    (0.001, 2000)
    >>> lo, hi = p["false_alarm_ci"]
    >>> 0 < lo < 0.001 < hi < 0.004
    True
    >>> math.isnan(pooled_false_alarms([{"false_alarm_rate": 0.0}])["false_alarm_pooled"])
    True
    """
    none = {"false_alarm_samples": math.nan, "fault_free_samples": math.nan,
            "false_alarm_pooled": math.nan, "false_alarm_ci": (math.nan, math.nan)}
    k = n = 0
    rated = [r for r in results if _finite([r.get("false_alarm_rate")])]
    for r in rated:
        kr, nr = (_count(r.get(f, math.nan)) for f in ("false_alarm_samples",
                                                       "fault_free_samples"))
        if kr is None or nr is None:
            return none
        k, n = k + kr, n + nr
    if not rated or n == 0:
        return none
    from ..metrics import clopper_pearson

    return {"false_alarm_samples": k, "fault_free_samples": n, "false_alarm_pooled": k / n,
            "false_alarm_ci": clopper_pearson(k, n, level)}


def summarize(results):
    """Aggregate per configuration, estimator and fault.

    Mean and standard deviation of each metric; the false-alarm rate also pooled over
    the runs with its 95 % Clopper-Pearson interval (:func:`pooled_false_alarms`,
    which treats samples as independent: optimistic for tests whose alarms cluster).

    Returns
    -------
    list of dict
        Keys ``config``, ``estimator``, ``fault``, ``runs``, ``failed``, ``fault_rmse``,
        ``fault_max_error``, ``detection_delay``, ``false_alarm_rate``,
        ``tracking_rmse``, ``tracking_max`` (each ``{"mean", "std", "n"}`` over the
        successful runs with a finite value), ``false_alarm_pooled``,
        ``false_alarm_ci``, ``false_alarm_samples``, ``fault_free_samples`` (of
        :func:`pooled_false_alarms`, NaN without counts), ``missed_detection_rate``
        and ``us_per_step`` (mean), in first-seen order.

    Examples
    --------
    >>> rows = [{"config": "c", "estimator": "e", "fault": "f", "status": "ok",
    ...          "fault_rmse": x, "missed_detection": False, "us_per_step": 1.0}
    ...         for x in (1.0, 3.0)]
    >>> s = summarize(rows)[0]
    >>> s["runs"], s["fault_rmse"]["mean"], round(s["fault_rmse"]["std"], 4)
    (2, 2.0, 1.4142)
    """
    groups = {}
    for r in results:
        groups.setdefault((r["config"], r["estimator"], r["fault"]), []).append(r)
    out = []
    for (c, e, f), rows in groups.items():
        ok = [r for r in rows if r.get("status") == "ok"]
        row = {"config": c, "estimator": e, "fault": f, "runs": len(rows),
               "failed": len(rows) - len(ok)}
        for name in ("fault_rmse", "fault_max_error", "detection_delay", "false_alarm_rate",
                     "tracking_rmse", "tracking_max"):
            row[name] = _stats(r.get(name) for r in ok)
        row.update(pooled_false_alarms(ok))
        missed = [r.get("missed_detection") for r in ok]
        missed = [bool(m) for m in missed if isinstance(m, (bool, np.bool_))
                  or (isinstance(m, (int, float)) and math.isfinite(m))]
        row["missed_detection_rate"] = float(np.mean(missed)) if missed else math.nan
        us = _finite(r.get("us_per_step") for r in ok)
        row["us_per_step"] = float(np.mean(us)) if us else math.nan
        # isolating estimators only (absent or NaN elsewhere, and in older files)
        for name in ("isolation_accuracy", "time_to_isolate"):
            row[name] = _stats(r.get(name, math.nan) for r in ok)
        right = [r.get("isolated_correctly") for r in ok]
        right = [bool(v) for v in right if isinstance(v, (bool, np.bool_))
                 or (isinstance(v, (int, float)) and math.isfinite(v))]
        row["isolated_correctly_rate"] = float(np.mean(right)) if right else math.nan
        target = _finite(r.get("false_alarm_target", math.nan) for r in ok)
        row["false_alarm_target"] = float(np.mean(target)) if target else math.nan
        out.append(row)
    return out


def _pm(st, scale=1.0, nd=3):
    if st["n"] == 0:
        return "-"
    return f"{st['mean'] * scale:.{nd}f} ± {st['std'] * scale:.{nd}f}"


def _rate_ci(r, nd=3):
    """The pooled false-alarm rate of a summary row with its interval, in % (internal).

    ``rate [lo, hi]`` with the bounds rounded outwards (the printed interval contains
    the computed one); ``mean ± std (no CI)`` for a row without counts.
    """
    rate, ci = r.get("false_alarm_pooled", math.nan), r.get("false_alarm_ci")
    if not (isinstance(rate, float) and math.isfinite(rate)) or ci is None:
        st = r.get("false_alarm_rate", {"n": 0})
        return "-" if st["n"] == 0 else f"{_pm(st, 100, nd)} (no CI)"
    q = 10.0 ** nd
    lo, hi = math.floor(100 * ci[0] * q) / q, math.ceil(100 * ci[1] * q) / q
    return f"{100 * rate:.{nd}f} [{lo:.{nd}f}, {hi:.{nd}f}]"


def markdown_table(summary):
    """Markdown table of :func:`summarize` rows.

    One row per configuration, fault and estimator.
    Delays are in ms; the false-alarm rate is alarm time per second of fault-free time,
    in %, pooled over the runs (fault-free samples with an alarm / fault-free samples)
    with its 95 % Clopper-Pearson interval, ``0.097 [0.076, 0.122]``; the interval
    treats samples as independent, so it is too narrow where alarms cluster in time
    (:func:`pooled_false_alarms`). Rows without the counts (results written before
    they were recorded) show the mean ± std over runs, marked ``(no CI)``.

    Examples
    --------
    >>> from sftc.campaign import Campaign, run_campaign
    >>> c = Campaign(configs=("paper",), estimators=("uio",), faults=("bias",),
    ...              seeds=2, t_final=0.3, measurement_noise=0.0)
    >>> table = markdown_table(run_campaign(c, progress=False).summary())
    >>> print(table.splitlines()[2][:30])
    | paper | bias | uio | 2 | 0 |...
    """
    head = ("| config | fault | estimator | runs | failed | fault RMSE | fault max err "
            "| detection delay [ms] | false alarms [%] | missed [%] | tracking RMS "
            "| tracking max | us/step |")
    lines = [head, "|" + "---|" * 13]
    for r in summary:
        miss = r["missed_detection_rate"]
        us = r["us_per_step"]
        lines.append("| " + " | ".join([
            r["config"], r["fault"], r["estimator"], str(r["runs"]), str(r["failed"]),
            _pm(r["fault_rmse"], nd=4), _pm(r["fault_max_error"], nd=3),
            _pm(r["detection_delay"], 1e3, 1), _rate_ci(r),
            "-" if not math.isfinite(miss) else f"{100 * miss:.0f}",
            _pm(r["tracking_rmse"], nd=4), _pm(r["tracking_max"], nd=3),
            "-" if not math.isfinite(us) or r["estimator"] == "none" else f"{us:.2f}",
        ]) + " |")
    return "\n".join(lines)


def isolation_table(summary):
    """Markdown table of the isolation metrics of :func:`summarize` rows.

    Only the rows of isolating estimators (a finite ``false_alarm_target``); empty
    string when there are none. Times in ms, rates in %; the false-alarm rate pooled
    over the runs with its 95 % Clopper-Pearson interval, as in :func:`markdown_table`
    (too narrow where alarms cluster in time, as those of the bank's tests do).

    Examples
    --------
    >>> row = {"config": "triplex", "estimator": "uio-bank", "fault": "bias", "runs": 2,
    ...        "failed": 0, "isolated_correctly_rate": 1.0, "false_alarm_target": 1e-3,
    ...        "isolation_accuracy": {"mean": 0.99, "std": 0.01, "n": 2},
    ...        "time_to_isolate": {"mean": 1e-3, "std": 0.0, "n": 2},
    ...        "false_alarm_rate": {"mean": 1.2e-3, "std": 1e-4, "n": 2}}
    >>> print(isolation_table([row]).splitlines()[2][:65])
    | triplex | bias | uio-bank | 2 | 100 | 99.0 ± 1.0 | 1.0 ± 0.0 |
    >>> print(isolation_table([row]).splitlines()[2].split(" | ")[7])
    0.120 ± 0.010 (no CI)
    >>> row.update(false_alarm_pooled=0.0012, false_alarm_ci=(0.00076, 0.00183))
    >>> print(isolation_table([row]).splitlines()[2].split(" | ")[7])
    0.120 [0.076, 0.183]
    """
    rows = [r for r in summary if math.isfinite(r.get("false_alarm_target", math.nan))]
    if not rows:
        return ""
    lines = ["| config | fault | estimator | runs | isolated correctly [%] "
             "| isolation accuracy [%] | time to isolate [ms] | false alarms [%] "
             "| target [%] |", "|" + "---|" * 9]
    for r in rows:
        ok = r["isolated_correctly_rate"]
        lines.append("| " + " | ".join([
            r["config"], r["fault"], r["estimator"], str(r["runs"]),
            "-" if not math.isfinite(ok) else f"{100 * ok:.0f}",
            _pm(r["isolation_accuracy"], 100, 1), _pm(r["time_to_isolate"], 1e3, 1),
            _rate_ci(r), f"{100 * r['false_alarm_target']:.3f}",
        ]) + " |")
    return "\n".join(lines)


def _json_safe(obj):
    if isinstance(obj, dict):
        return {k: _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_safe(v) for v in obj]
    if isinstance(obj, (np.bool_, bool)):
        return bool(obj)
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


def _check_path(path):
    """``path`` as a file name (str or os.PathLike): an int is refused, open() would
    take it for a file descriptor (internal)."""
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"path must be a file name (str or os.PathLike); found "
                        f"{type(path).__name__}")


def write_json(results, path, *, campaign=None, extra=None):
    """Write the summary and the runs as JSON (NaN as null).

    The document is ``{"campaign", "results": summary, "runs": results}``.

    Examples
    --------
    >>> import json, os, tempfile
    >>> from sftc.campaign import Campaign, run_campaign
    >>> c = Campaign(configs=("paper",), estimators=("uio",), faults=("bias",),
    ...              seeds=2, t_final=0.3, measurement_noise=0.0)
    >>> res = run_campaign(c, progress=False)
    >>> path = write_json(res, os.path.join(tempfile.mkdtemp(), "runs.json"), campaign=c)
    >>> with open(path) as fh:
    ...     doc = json.load(fh)
    >>> sorted(doc), doc["campaign"]["seeds"], len(doc["runs"])
    (['campaign', 'results', 'runs'], [0, 1], 2)
    """
    doc = {"campaign": None if campaign is None else campaign.params(),
           "results": summarize(results), "runs": list(results)}
    if campaign is not None:
        doc["campaign"].update(configs=list(campaign.configs),
                               estimators=list(campaign.estimators),
                               seeds=list(campaign.seeds))
    if extra:
        doc.update(extra)
    _check_path(path)
    with open(path, "w") as fh:
        json.dump(_json_safe(doc), fh, indent=1)
    return path


def write_csv(results, path):
    """Write one CSV row per run (:data:`RESULT_FIELDS`).

    Examples
    --------
    >>> import os, tempfile
    >>> from sftc.campaign import Campaign, run_campaign
    >>> c = Campaign(configs=("paper",), estimators=("uio",), faults=("bias",),
    ...              seeds=2, t_final=0.3, measurement_noise=0.0)
    >>> path = write_csv(run_campaign(c, progress=False),
    ...                  os.path.join(tempfile.mkdtemp(), "runs.csv"))
    >>> [(r["seed"], r["status"]) for r in read_csv(path)]
    [(0, 'ok'), (1, 'ok')]
    """
    _check_path(path)
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(RESULT_FIELDS), extrasaction="ignore")
        w.writeheader()
        for r in results:
            w.writerow({k: r.get(k, "") for k in RESULT_FIELDS})
    return path


def read_csv(path):
    """Read a file of :func:`write_csv` back into result dicts (typed).

    Examples
    --------
    >>> import os, tempfile
    >>> rows = [{"config": "paper", "estimator": "uio", "fault": "bias", "seed": 3,
    ...          "status": "ok", "fault_rmse": 0.5}]
    >>> back = read_csv(write_csv(rows, os.path.join(tempfile.mkdtemp(), "r.csv")))
    >>> back[0]["seed"], back[0]["fault_rmse"], back[0]["status"]
    (3, 0.5, 'ok')
    """
    ints = ("seed", "n_steps", "batch_size")
    strs = ("config", "estimator", "fault", "campaign_key", "status", "error")
    out = []
    with open(path, newline="") as fh:
        for row in csv.DictReader(fh):
            r = {}
            for k, v in row.items():
                if k in strs:
                    r[k] = v
                elif k in ints:
                    r[k] = int(float(v)) if v not in ("", "nan") else 0
                elif k in COUNT_FIELDS:
                    r[k] = int(float(v)) if v not in ("", "nan") else math.nan
                elif v in ("True", "False"):
                    r[k] = v == "True"
                else:
                    r[k] = float(v) if v != "" else math.nan
            out.append(r)
    return out


def to_dataframe(results):
    """The results as a pandas DataFrame (pandas optional).

    Examples
    --------
    >>> rows = [{"config": "paper", "estimator": "uio", "fault": "bias", "seed": 3,
    ...          "status": "ok", "fault_rmse": 0.5}]
    >>> import pytest
    >>> _ = pytest.importorskip("pandas")
    >>> df = to_dataframe(rows)
    >>> df.shape[0], df.loc[0, "estimator"], float(df.loc[0, "fault_rmse"])
    (1, 'uio', 0.5)
    """
    from ..exceptions import require

    pd = require("pandas", "pandas")
    return pd.DataFrame(list(results), columns=list(RESULT_FIELDS))


class CampaignResults(list):
    """Result dicts of :func:`run_campaign`, with writers.

    Examples
    --------
    >>> res = CampaignResults([{"seed": 0, "status": "ok"}], campaign=None)
    >>> len(res), res.campaign is None, isinstance(res, list)
    (1, True, True)
    """

    def __init__(self, items=(), campaign=None):
        super().__init__(items)
        self.campaign = campaign

    def summary(self):
        """:func:`summarize` of these results.

        Examples
        --------
        >>> from sftc.campaign import Campaign, run_campaign
        >>> c = Campaign(configs=("paper",), estimators=("uio",), faults=("bias",),
        ...              seeds=1, t_final=0.3, measurement_noise=0.0)
        >>> res = run_campaign(c, progress=False)
        >>> [(r["config"], r["fault"], r["runs"], r["failed"]) for r in res.summary()]
        [('paper', 'bias', 1, 0)]
        """
        return summarize(self)

    def markdown(self):
        """:func:`markdown_table` of the summary.

        Examples
        --------
        >>> from sftc.campaign import Campaign, run_campaign
        >>> c = Campaign(configs=("paper",), estimators=("uio",), faults=("bias",),
        ...              seeds=1, t_final=0.3, measurement_noise=0.0)
        >>> res = run_campaign(c, progress=False)
        >>> print(res.markdown().splitlines()[2][:30])
        | paper | bias | uio | 1 | 0 |...
        """
        return markdown_table(self.summary())

    def to_csv(self, path):
        """:func:`write_csv`.

        Examples
        --------
        >>> import os, tempfile
        >>> res = CampaignResults([{"config": "paper", "estimator": "uio", "fault": "bias",
        ...                         "seed": 0, "status": "ok", "fault_rmse": 0.5},
        ...                        {"config": "paper", "estimator": "uio", "fault": "bias",
        ...                         "seed": 1, "status": "error", "error": "boom"}])
        >>> path = res.to_csv(os.path.join(tempfile.mkdtemp(), "runs.csv"))
        >>> [(r["seed"], r["status"]) for r in read_csv(path)]
        [(0, 'ok'), (1, 'error')]
        """
        return write_csv(self, path)

    def to_json(self, path, **kw):
        """:func:`write_json` (with the campaign's parameters).

        Examples
        --------
        >>> import json, os, tempfile
        >>> from sftc.campaign import Campaign, run_campaign
        >>> c = Campaign(configs=("paper",), estimators=("uio",), faults=("bias",),
        ...              seeds=1, t_final=0.3, measurement_noise=0.0)
        >>> res = run_campaign(c, progress=False)
        >>> path = res.to_json(os.path.join(tempfile.mkdtemp(), "runs.json"))
        >>> with open(path) as fh:
        ...     doc = json.load(fh)
        >>> sorted(doc), doc["campaign"]["seeds"], len(doc["runs"])
        (['campaign', 'results', 'runs'], [0], 1)
        """
        return write_json(self, path, campaign=self.campaign, **kw)

    def to_dataframe(self):
        """:func:`to_dataframe`.

        Examples
        --------
        >>> import pytest
        >>> _ = pytest.importorskip("pandas")
        >>> res = CampaignResults([{"config": "paper", "estimator": "uio", "fault": "bias",
        ...                         "seed": 0, "status": "ok", "fault_rmse": 0.5},
        ...                        {"config": "paper", "estimator": "uio", "fault": "bias",
        ...                         "seed": 1, "status": "error", "error": "boom"}])
        >>> df = res.to_dataframe()
        >>> df.shape[0], list(df["status"])
        (2, ['ok', 'error'])
        """
        return to_dataframe(self)

    def failures(self):
        """The failed runs.

        Examples
        --------
        >>> res = CampaignResults([{"config": "paper", "estimator": "uio", "fault": "bias",
        ...                         "seed": 0, "status": "ok", "fault_rmse": 0.5},
        ...                        {"config": "paper", "estimator": "uio", "fault": "bias",
        ...                         "seed": 1, "status": "error", "error": "boom"}])
        >>> [(r["seed"], r["error"]) for r in res.failures()]
        [(1, 'boom')]
        """
        return [r for r in self if r.get("status") != "ok"]
