"""Summaries, tables and writers of campaign results; :class:`CampaignResults`.

Part of :mod:`sftc.campaign`, which re-exports the public names.
"""

import csv
import json
import math
import os

import numpy as np

from ._spec import RESULT_FIELDS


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


def summarize(results):
    """Aggregate per configuration, estimator and fault.

    Mean and standard deviation of each metric.

    Returns
    -------
    list of dict
        Keys ``config``, ``estimator``, ``fault``, ``runs``, ``failed``, ``fault_rmse``,
        ``fault_max_error``, ``detection_delay``, ``false_alarm_rate``,
        ``tracking_rmse``, ``tracking_max`` (each ``{"mean", "std", "n"}`` over the
        successful runs with a finite value), ``missed_detection_rate`` and
        ``us_per_step`` (mean), in first-seen order.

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


def markdown_table(summary):
    """Markdown table of :func:`summarize` rows.

    One row per configuration, fault and estimator.
    Delays are in ms; the false-alarm rate is alarm time per second of fault-free time,
    in %.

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
            _pm(r["detection_delay"], 1e3, 1), _pm(r["false_alarm_rate"], 100, 2),
            "-" if not math.isfinite(miss) else f"{100 * miss:.0f}",
            _pm(r["tracking_rmse"], nd=4), _pm(r["tracking_max"], nd=3),
            "-" if not math.isfinite(us) or r["estimator"] == "none" else f"{us:.2f}",
        ]) + " |")
    return "\n".join(lines)


def isolation_table(summary):
    """Markdown table of the isolation metrics of :func:`summarize` rows.

    Only the rows of isolating estimators (a finite ``false_alarm_target``); empty
    string when there are none. Times in ms, rates in %.

    Examples
    --------
    >>> row = {"config": "triplex", "estimator": "uio-bank", "fault": "bias", "runs": 2,
    ...        "failed": 0, "isolated_correctly_rate": 1.0, "false_alarm_target": 1e-3,
    ...        "isolation_accuracy": {"mean": 0.99, "std": 0.01, "n": 2},
    ...        "time_to_isolate": {"mean": 1e-3, "std": 0.0, "n": 2},
    ...        "false_alarm_rate": {"mean": 1.2e-3, "std": 1e-4, "n": 2}}
    >>> print(isolation_table([row]).splitlines()[2])
    | triplex | bias | uio-bank | 2 | 100 | 99.0 ± 1.0 | 1.0 ± 0.0 | 0.120 ± 0.010 | 0.100 |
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
            _pm(r["false_alarm_rate"], 100, 3), f"{100 * r['false_alarm_target']:.3f}",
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
