"""Execution of campaigns: tasks in-process or on an executor (processes, Dask),
time budgets, durable results files.

Part of :mod:`sftc.campaign`, which re-exports the public names.
"""

import math
import os
import sys
from concurrent.futures import as_completed

from ..results import open_results, run_key
from ._evaluate import _failed, _run_batch
from ._guard import RunTimeout
from ._report import CampaignResults
from ._spec import Campaign


def _run_task(campaign, config, estimator, runs, run_timeout=None, keep=()):
    """Run one task, its ``runs`` ``(fault, seed)``; on error, its halves (picklable, top
    level). The rows of the runs in ``keep`` carry their signals (see ``keep_signals``
    of run_campaign)."""
    runs = tuple(runs)
    try:
        return _run_batch(campaign, config, estimator, runs, run_timeout, keep)
    except RunTimeout as exc:  # every run of the batch: they advance in lock-step
        budget = f"{run_timeout:g} s per run x {len(runs)} runs of the batch"
        return [{**_failed(campaign, config, estimator, f, s, exc),
                 "status": "timeout", "error": f"RunTimeout: {exc} ({budget})",
                 "batch_size": len(runs)} for f, s in runs]
    except Exception as exc:
        if len(runs) == 1:  # the one run that fails: recorded, not fatal
            return [_failed(campaign, config, estimator, *runs[0], exc)]
    half = len(runs) // 2
    return (_run_task(campaign, config, estimator, runs[:half], run_timeout, keep)
            + _run_task(campaign, config, estimator, runs[half:], run_timeout, keep))


# --------------------------------------------------------------------------- runner
def _progress(total, progress):
    if progress is False:
        return None
    if progress is None and not (hasattr(sys.stderr, "isatty") and sys.stderr.isatty()):
        return None
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    return tqdm(total=total, unit="run", desc="campaign", file=sys.stderr)


def _kept_runs(campaign, keep_signals):
    """The runs whose signals are kept, checked (internal)."""
    runs, keep = set(campaign.runs()), set()
    for run in () if keep_signals is None else keep_signals:
        if not isinstance(run, tuple) or run not in runs:
            raise ValueError("keep_signals must hold runs of the campaign, tuples (config, "
                             f"estimator, fault, seed) as in Campaign.runs(); found {run!r}")
        keep.add(run)
    return keep


def _kept(task, keep):
    """The ``(fault, seed)`` of a task whose signals are kept (internal)."""
    return tuple(r for r in task[2] if (*task[:2], *r) in keep)


def _take_signals(rows, signals):
    """Move the kept signals of task rows to ``signals`` (not to the file; internal)."""
    for r in rows:
        sig = r.pop("signals", None)
        if sig is not None:
            signals[(r["config"], r["estimator"], r["fault"], r["seed"])] = sig


def run_campaign(campaign, *, executor=None, progress=None, results=None, resume=False,
                 run_timeout=None, keep_signals=None):
    """Run every run of a campaign; return one result dict per run.

    Parameters
    ----------
    campaign : Campaign
    executor : concurrent.futures.Executor, optional
        Where the tasks run (``ProcessPoolExecutor``, ``ThreadPoolExecutor``, Dask's
        ``Client(...).get_executor()``); in-process, one task after the other, when
        omitted. The executor is not shut down.
    progress : bool, optional
        tqdm progress bar; default: when stderr is a terminal and tqdm is installed.
    results : str or os.PathLike, optional
        A JSON Lines results file (:mod:`sftc.results`): the runs of each task are
        appended and fsync'ed as soon as the task completes.
    resume : bool
        With ``results``: continue the file. Its header must describe this campaign
        (else :class:`sftc.results.ResultsMismatchError`); every task whose runs are all
        in the file is skipped, every other task is run whole (see Notes) and only its
        missing runs are appended. Without ``resume`` an existing file is refused
        (``FileExistsError``).
    run_timeout : float, optional
        Time budget of a run, s (see Notes). Runs that exceed it are recorded with
        ``status="timeout"``.
    keep_signals : set of tuple, optional
        Runs ``(config, estimator, fault, seed)`` whose signals are kept, as simulated,
        in the results' ``signals`` (for plots, ``sftc.benchmark.write_plots``).

    Returns
    -------
    CampaignResults
        A list of dicts (fields :data:`RESULT_FIELDS`), in the order of
        :meth:`Campaign.runs`, whatever the order of completion; ``signals``: run ->
        ``timepts``, ``reference``, ``position``, ``shat``, ``true_fault`` (as
        :func:`simulate_run`) for the kept runs completed in this call.

    See Also
    --------
    Campaign : What a campaign runs.
    load_campaign : A campaign from a TOML file.
    read_results : Read a durable results file back.

    Notes
    -----
    Resume re-runs a partially recorded task whole (and keeps the recorded runs) because
    a run's ``batch_size`` field, and in a batch of one run its numbers at rounding
    level, depend on the batch it was simulated in; so a resumed campaign gives exactly
    the results of an uninterrupted one (but :data:`TIMING_FIELDS`). With the fsync'ed, one-write-per-task appends a
    partially recorded task only arises from a torn last write.

    Runs lost by the executor (a task whose future raises, e.g. a worker lost more
    often than Dask's retries allow) are returned as failed but not written to the
    results file, so that ``resume`` runs them again. Failed and timed-out runs are
    written, and skipped on resume.

    The time budget of a task of n runs is ``run_timeout * n`` of wall-clock
    simulation time (the runs of a batch advance in lock-step and cannot be timed
    apart: when the budget is exceeded, every run of the task is recorded as timed
    out; use ``batch_size=1`` for a strictly per-run budget). It is checked between
    simulation steps, by the plant wrapper: a single step that never returns is not
    interrupted; building the configuration and the estimator is not counted.

    Examples
    --------
    >>> c = Campaign(configs=("paper",), estimators=("uio", "none"), faults=("bias",),
    ...              seeds=2, t_final=0.2, measurement_noise=0.0)
    >>> res = run_campaign(c, progress=False)
    >>> [(r["estimator"], r["seed"], r["status"]) for r in res]
    [('uio', 0, 'ok'), ('uio', 1, 'ok'), ('none', 0, 'ok'), ('none', 1, 'ok')]
    >>> res.summary()[0]["runs"]
    2
    """
    if not isinstance(campaign, Campaign):
        raise TypeError(f"campaign must be a Campaign; found {type(campaign).__name__}")
    if run_timeout is not None:
        if isinstance(run_timeout, bool) or not isinstance(run_timeout, (int, float)) \
                or not math.isfinite(run_timeout) or run_timeout <= 0:
            raise ValueError(f"run_timeout must be a finite positive number of seconds; "
                             f"found {run_timeout!r}")
        run_timeout = float(run_timeout)
    for name, val in (("resume", resume), ("progress", progress)):
        if not (isinstance(val, bool) or (val is None and name == "progress")):
            allowed = "None, True or False" if name == "progress" else "True or False"
            raise TypeError(f"{name} must be {allowed}; found {val!r}")
    if executor is not None and not callable(getattr(executor, "submit", None)):
        raise TypeError("executor must be a concurrent.futures.Executor (with a submit "
                        f"method) or None; found {type(executor).__name__}")
    if results is not None and not isinstance(results, (str, os.PathLike)):
        raise TypeError("results must be a path (str or os.PathLike) or None; found "
                        f"{type(results).__name__}")
    if resume and results is None:
        raise ValueError("resume=True needs a results file (results=...)")
    keep = _kept_runs(campaign, keep_signals)
    writer = None
    if results is not None:
        writer = open_results(results, campaign, resume=resume)
    done_keys = {} if writer is None else writer.done
    keys = {f.name: campaign.key(f.name) for f in campaign.faults}

    def key(config, estimator, fault, seed):
        return (config, estimator, fault, seed, keys[fault])

    tasks = [t for t in campaign.tasks()
             if not all(key(*t[:2], f, s) in done_keys for f, s in t[2])]
    done, signals = [[r for r in done_keys.values()]], {}

    def record(rows, write=True):
        _take_signals(rows, signals)
        new = [r for r in rows if run_key(r) not in done_keys]
        if writer is not None and write:
            writer.append(new)
            for r in new:
                done_keys[run_key(r)] = r
        done.append(new)
        if bar is not None:
            bar.update(len(new))

    total = len(campaign.runs())
    bar = _progress(total, progress)
    if bar is not None and done[0]:
        bar.update(len(done[0]))
    try:
        if executor is None:
            for task in tasks:
                record(_run_task(campaign, *task, run_timeout, _kept(task, keep)))
        else:
            futures = {executor.submit(_run_task, campaign, *task, run_timeout,
                                       _kept(task, keep)): task for task in tasks}
            for fut in as_completed(futures):
                task = futures[fut]
                try:
                    rows, lost = fut.result(), False
                except Exception as exc:  # lost worker, pickling error, ...
                    rows, lost = [_failed(campaign, *task[:2], f, s, exc)
                                  for f, s in task[2]], True
                record(rows, write=not lost)
    finally:
        if bar is not None:
            bar.close()
        if writer is not None:
            writer.close()
    order = {k: i for i, k in enumerate(campaign.runs())}
    flat = [r for chunk in done for r in chunk
            if (r["config"], r["estimator"], r["fault"], r["seed"]) in order]
    flat.sort(key=lambda r: order[(r["config"], r["estimator"], r["fault"], r["seed"])])
    out = CampaignResults(flat, campaign=campaign)
    out.signals = signals
    return out
