"""Per-run evaluation of campaigns: signals, one batch in the closed loop, metrics.

Part of :mod:`sftc.campaign`, which re-exports the public names.
"""

import math
import numbers
import time
import traceback

import numpy as np

from .._validate import as_int
from ._estimators import _FACTORIES
from ._injector import SensorFaultInjector
from ._guard import _GuardedPlant
from ._estimators import ISOLATING_CONFIGS
from ._spec import RESULT_FIELDS, Campaign, _draw_fault  # noqa: F401  (Campaign: doctests)
from ._spec import COUNT_FIELDS, _seq

#: time (s) at the start of each run excluded from the measured false-alarm rate of an
#: isolating bank (the members' start-up transient), as in :func:`sftc.casestudy.triplex.run_triplex`
BANK_BURN_IN = 0.2


_CONFIG_CACHE = {}


def configuration(name, substeps=None):
    """The case-study configuration ``name`` a campaign runs, built once per process.

    :func:`sftc.casestudy.build_configuration` with ``substeps``, cached (the paper's
    observer is uncertified by design, so its :class:`~sftc.CertificateWarning` is not
    repeated for every batch).
    """
    key = (name, substeps)
    if key not in _CONFIG_CACHE:
        import warnings

        from ..casestudy import build_configuration
        from ..exceptions import CertificateWarning

        with warnings.catch_warnings():
            # the paper's observer is uncertified by design (docs/theory.rst, ill-posed section)
            warnings.simplefilter("ignore", CertificateWarning)
            _CONFIG_CACHE[key] = build_configuration(name, substeps=substeps)
    return _CONFIG_CACHE[key]


class _Timed:
    """Proxy timing an estimator's batch calls (internal).

    The estimator's bound methods and the clock are looked up once: per step the proxy
    adds two calls of the clock around each of the two calls it times, and nothing else.
    """

    def __init__(self, est):
        self._est = est
        self.seconds = 0.0
        self.steps = 0
        self._correct, self._advance = est.batch_correct, est.batch_advance

    def __getattr__(self, name):
        return getattr(self._est, name)

    def batch_start(self, N, xbar0, y0):
        return self._est.batch_start(N, xbar0, y0)

    def batch_correct(self, state, y, _clock=time.perf_counter):
        t0 = _clock()
        out = self._correct(state, y)
        self.seconds += _clock() - t0
        self.steps += 1
        return out

    def batch_advance(self, state, xhat, y, u, _clock=time.perf_counter):
        t0 = _clock()
        out = self._advance(state, xhat, y, u)
        self.seconds += _clock() - t0
        return out


class _BankRecorder(_Timed):
    """Timing proxy of a :class:`sftc.UIOBank` that records its decisions (internal).

    Per sample: the bank's ``alarm`` (N,), ``isolated`` hypothesis (N,) and ``score``
    (N,), the bank score ``max_i g_i / h_i`` (the bank alarms when it exceeds 1), read
    from the bank's pending step after each ``batch_correct``.
    """

    def __init__(self, est):
        super().__init__(est)
        self.alarm, self.isolated, self.score = [], [], []

    def batch_correct(self, state, y):
        out = super().batch_correct(state, y)
        pend = state["pending"]
        self.alarm.append(pend["alarm"])
        self.isolated.append(pend["prev"])
        self.score.append(np.max(pend["g"] / self._est.detector_.thresholds, axis=1))
        return out

    def record(self):
        """``(alarm (N, T) bool, isolated (N, T) int, score (N, T))``."""
        return (np.stack(self.alarm, axis=1), np.stack(self.isolated, axis=1),
                np.stack(self.score, axis=1))


def faulty_sensor(seed, p=3):
    """The sensor an isolating configuration's fault lands on in run ``seed``.

    ``numpy.random.default_rng(seed).integers(p)``: the rule of
    :func:`sftc.casestudy.triplex.run_triplex`, so that a campaign's seed and ``sftc reproduce
    triplex --seed`` fault the same sensor; it does not depend on the fault kind (common
    random numbers across faults and estimators).

    Examples
    --------
    >>> [faulty_sensor(s) for s in range(6)]
    [2, 1, 2, 2, 2, 2]
    """
    _nonneg_int("seed", seed)
    if isinstance(p, bool) or not isinstance(p, numbers.Integral) or p < 1:
        raise ValueError(f"p must be the number of sensors, an int >= 1; found {p!r}")
    return int(np.random.default_rng(int(seed)).integers(p))


def _nonneg_int(name, value):
    """``value`` as an int >= 0, else an error naming it (internal)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 0:
        raise ValueError(f"{name} must be a non-negative int; found {value!r}")
    return int(value)


# --------------------------------------------------------------------------- one batch
def _signals(campaign, cfg, spec, seeds):
    """Scenario signals of a batch (internal).

    Returns ``(timepts, reference, drawn, failures)`` with ``drawn`` a list of
    ``(seed, FaultSignal, disturbance (T,), noise (p, T))`` for the seeds whose fault
    could be generated and ``failures`` a list of ``(seed, exception)``.
    """
    sc0 = campaign.scenario(seeds[0])
    t = sc0.timepts
    p = cfg.Fs.shape[0]
    drawn, failures = [], []
    for s in seeds:
        sc = campaign.scenario(s)
        try:
            f = _draw_fault(campaign, spec, s, t)
            if f.values.shape != t.shape:
                raise ValueError(f"the fault {spec.name!r} has {f.values.shape[0]} samples; "
                                 f"the scenario has {t.size}")
        except Exception as exc:  # recorded per seed, not fatal
            failures.append((s, exc))
            continue
        drawn.append((s, f, sc.disturbance_signal(), sc.noise(n_runs=p)))
    return t, sc0.reference(), drawn, failures


# what the metrics of a batch read (run_metrics, isolation_run_metrics, the finiteness
# check of run_batch): the simulator stores only these
BATCH_RECORD = ("position", "control", "shat", "xhat", "alarm")


def _simulate(campaign, cfg, estimator, t, ref, faults, dist, noise, deadline=None, *,
              Fs=None, feedback=0, threshold=None, timer=_Timed, record=None):
    """Simulate one batch (internal).

    ``Fs``, ``feedback``, ``threshold``: the sensor the faults enter (default the
    configuration's ``Fs``), the one the PID feeds back, the threshold of (56) (default
    the campaign's); ``record``: the signals kept (default all). Returns ``(signals, equivalent fault (N, q, T), timer, plant
    errors)``.
    """
    from ..simulate import simulate_closed_loop

    timed = None if estimator is None else timer(estimator)
    Fs = cfg.Fs if Fs is None else Fs
    q, N = Fs.shape[1], len(faults)
    guard = _GuardedPlant(cfg.plant, N, deadline)
    common = dict(timepts=t, reference=ref, Fs=Fs, disturbance=dist, feedback=feedback,
                  threshold=campaign.threshold if threshold is None else threshold,
                  initial_state=cfg.plant.initial, record=record)
    additive = [f.mode == "additive" for f in faults]
    # additive faults through ``fault`` (zero on the other runs)
    S = None if not any(additive) else np.stack([np.repeat(
        (f.values if a else np.zeros_like(f.values))[None, :], q, axis=0)
        for f, a in zip(faults, additive)])
    if all(additive):
        with np.errstate(invalid="ignore"):
            sig = simulate_closed_loop(guard, timed, _gains(), fault=S, noise=noise, **common)
        return sig, S, timed, guard.errors
    # faults that depend on the true measurement (stuck-at, gain): the simulator's
    # sensor_fault hook, which records the equivalent additive fault in sig.fault. With
    # both kinds in one batch (a task spans faults) the hook passes the additive runs on
    # (their fault zero there) and the simulator adds the two: the additive runs are
    # computed as in a batch of their own
    inj = SensorFaultInjector([_zero(f) if a else f for f, a in zip(faults, additive)], Fs)
    with np.errstate(invalid="ignore"):
        sig = simulate_closed_loop(guard, timed, _gains(), fault=S, noise=noise,
                                   sensor_fault=inj, **common)
    return sig, sig.fault, timed, guard.errors


def _zero(fault):
    """An additive fault of zeros on ``fault``'s grid (internal)."""
    from ..faults import FaultSignal

    return FaultSignal(np.zeros_like(fault.values), [], "zero", mode="additive")


def _gains():
    from ..pid import PAPER_GAINS

    return PAPER_GAINS


def run_metrics(timepts, signals, run, fault_signal, true_fault, *, grace=0.0,
                estimated=True):
    """The metrics of one run (:data:`METRIC_FIELDS` and :data:`COUNT_FIELDS`).

    Parameters
    ----------
    timepts : ndarray, shape (T,)
    signals : ClosedLoopSignals
        A batch; ``run`` selects the row.
    run : int
    fault_signal : FaultSignal
        Gives the ground-truth intervals.
    true_fault : ndarray, shape (q, T)
        The (equivalent additive) fault that was applied.
    grace : float
        See :func:`sftc.metrics.false_alarm_rate`.
    estimated : bool
        False for a loop without estimator: fault and detection metrics are NaN.

    Examples
    --------
    >>> c = Campaign(configs=("paper",), faults=("bias",), seeds=1, t_final=0.3,
    ...              measurement_noise=0.0)
    >>> out = simulate_run(c, "paper", "uio", "bias", 0)
    >>> m = run_metrics(out["timepts"], out["signals"], 0, out["fault"],
    ...                 out["true_fault"])
    >>> m["fault_rmse"] == out["metrics"]["fault_rmse"], m["fault_rmse"] < 1e-3
    (True, True)
    >>> m["false_alarm_rate"] == m["false_alarm_samples"] / m["fault_free_samples"]
    True

    Returns
    -------
    dict

    Notes
    -----
    ``fault_rmse`` and ``fault_max_error``: RMS and max of ``shat - s`` over the whole
    record and every fault channel; ``detection_delay``: first alarm at or after the
    first onset, s (NaN if none); ``false_alarm_rate``: alarm time per second of
    fault-free time, ``grace`` after each interval excluded, and the samples it is
    measured on, ``fault_free_samples`` n, of which ``false_alarm_samples`` k carry an
    alarm (:func:`sftc.metrics.false_alarm_counts`; the rate is k / n on the uniform
    grid of a campaign); ``missed_detection``: some
    interval without alarm; ``tracking_rmse`` / ``tracking_max``: ``y_r - x_true``
    (position) over the whole record.
    """
    from .. import metrics

    from ..faults import FaultSignal

    N = signals.reference.shape[0]
    if isinstance(run, bool) or not isinstance(run, numbers.Integral) or not 0 <= run < N:
        raise ValueError(f"run must be a row of signals, an int in [0, {N - 1}]; found "
                         f"{run!r}")
    if not isinstance(estimated, (bool, np.bool_)):
        raise TypeError(f"estimated must be True or False; found {estimated!r}")
    ref, pos = signals.reference[run], signals.position[run]
    out = {"tracking_rmse": float(metrics.tracking_rms(timepts, ref, pos)),
           "tracking_max": float(metrics.tracking_max(timepts, ref, pos))}
    if not estimated:
        out.update(fault_rmse=math.nan, fault_max_error=math.nan, detection_delay=math.nan,
                   false_alarm_rate=math.nan, missed_detection=math.nan,
                   **dict.fromkeys(COUNT_FIELDS, math.nan))
        return out
    if not isinstance(fault_signal, FaultSignal):
        raise TypeError(f"fault_signal must be a FaultSignal; found "
                        f"{type(fault_signal).__name__}")
    if np.shape(true_fault) != signals.shat[run].shape:
        raise ValueError(f"true_fault must have shape {signals.shat[run].shape} (as the "
                         f"run's fault estimate); found {np.shape(true_fault)}")
    err = signals.shat[run] - true_fault
    alarm = signals.alarm[run]
    intervals = [iv for iv in fault_signal.intervals
                 if iv[0] <= timepts[-1] + 1e-9]
    onset = intervals[0][0] if intervals else math.nan
    out["fault_rmse"] = float(np.sqrt(np.mean(err ** 2)))
    out["fault_max_error"] = float(np.max(np.abs(err)))
    out["detection_delay"] = (float(metrics.detection_delay(timepts, alarm, onset))
                              if intervals else math.nan)
    out.update(_false_alarms(timepts, alarm, intervals, grace))
    out["missed_detection"] = (bool(metrics.missed_detection(timepts, alarm, intervals))
                               if intervals else math.nan)
    return out


def _false_alarms(timepts, alarm, intervals, grace):
    """``false_alarm_rate`` and the counts behind it (:data:`COUNT_FIELDS`) (internal)."""
    from .. import metrics

    k, n = metrics.false_alarm_counts(timepts, alarm, intervals, grace=grace)
    return {"false_alarm_rate": float(metrics.false_alarm_rate(timepts, alarm, intervals,
                                                               grace=grace)),
            "fault_free_samples": n, "false_alarm_samples": k}


def _result(campaign, config, estimator, fault, seed, **values):
    res = dict.fromkeys(RESULT_FIELDS, math.nan)
    res.update(config=config, estimator=estimator, fault=fault, seed=int(seed),
               campaign_key=campaign.key(fault), status="ok", error="")
    res.update(values)
    return res


def _failed(campaign, config, estimator, fault, seed, exc, n_steps=0, batch_size=0):
    text = "".join(traceback.format_exception_only(type(exc), exc)).strip()
    return _result(campaign, config, estimator, fault, seed, status="failed", error=text,
                   n_steps=n_steps, batch_size=batch_size)


def _run_batch(campaign, config, estimator_name, runs, run_timeout=None, keep=()):
    """Simulate the ``runs`` ``(fault, seed)`` in lock-step, whatever their faults
    (internal; may raise, RunTimeout on time-out). The rows of the runs in ``keep``
    carry their signals under ``"signals"`` (taken off by
    :func:`sftc.campaign.run_campaign`, its ``keep_signals``)."""
    cfg = configuration(config, campaign.substeps)
    est = _FACTORIES[estimator_name](cfg, campaign)
    out, drawn = {}, []
    for fault, seeds in _by_fault(runs):
        t, ref, got, failures = _signals(campaign, cfg, campaign.fault_spec(fault), seeds)
        out.update({(fault, s): _failed(campaign, config, estimator_name, fault, s, exc,
                                        t.size, 1) for s, exc in failures})
        drawn += [(fault, *d) for d in got]
    if not drawn:
        return [out[r] for r in runs]
    T = t.size
    deadline = None if run_timeout is None else time.perf_counter() + run_timeout * len(runs)
    for group, kw in _groups(config, cfg, est, drawn):
        t0 = time.perf_counter()
        sig, S, timed, errors = _simulate(campaign, cfg, est, t, ref, [d[2] for d in group],
                                          np.stack([d[3] for d in group]),
                                          np.stack([d[4] for d in group]), deadline,
                                          record=BATCH_RECORD, **kw)
        wall = time.perf_counter() - t0
        N = len(group)
        us = 0.0 if timed is None else 1e6 * timed.seconds / (T * N)
        for i, (fault, s, f, _, _) in enumerate(group):
            if i in errors:
                k, exc = errors[i]
                out[fault, s] = _failed(campaign, config, estimator_name, fault, s, exc, T, N)
                out[fault, s]["error"] = f"at t = {t[k]:.4g} s: {out[fault, s]['error']}"
                continue
            vals = [sig.position[i], sig.control[i]]
            if est is not None:
                vals += [sig.shat[i], sig.xhat[i]]
            if not all(np.all(np.isfinite(v)) for v in vals):
                bad = np.flatnonzero(~np.all(np.isfinite(np.vstack(
                    [np.atleast_2d(v) for v in vals])), axis=0))
                exc = FloatingPointError(f"non-finite signals from t = {t[bad[0]]:.4g} s")
                out[fault, s] = _failed(campaign, config, estimator_name, fault, s, exc, T, N)
                continue
            m = _metrics(campaign, t, sig, i, f, S[i], timed, kw, est is not None)
            out[fault, s] = _result(campaign, config, estimator_name, fault, s, n_steps=T,
                                    batch_size=N, us_per_step=us, wall_s=wall / N, **m)
            if (fault, s) in keep:
                out[fault, s]["signals"] = {"timepts": t, "reference": sig.reference[i],
                                            "position": sig.position[i],
                                            "shat": sig.shat[i], "true_fault": S[i]}
    return [out[r] for r in runs]


def _by_fault(runs):
    """``[(fault, seeds)]`` of ``runs`` ``(fault, seed)``, faults in order of first
    appearance (internal)."""
    by = {}
    for fault, seed in runs:
        by.setdefault(fault, []).append(seed)
    return list(by.items())


def _groups(config, cfg, est, drawn):
    """The batches a task simulates: ``[(drawn runs, _simulate options)]`` (internal).

    One batch, but on an isolating configuration one per faulty sensor
    (:func:`faulty_sensor`): there the fault enters that sensor (``Fs = e_j``), the PID
    feeds it back (so that the fault matters to the loop, as in
    :func:`sftc.casestudy.triplex.run_triplex`) and the threshold of (56) is 0 -- the bank
    decides, its fault estimate is zero while no hypothesis is isolated.
    """
    if config not in ISOLATING_CONFIGS:
        return [(drawn, {})]
    p = cfg.Fs.shape[0]
    by = {}
    for d in drawn:
        by.setdefault(faulty_sensor(d[1], p), []).append(d)
    return [(group, dict(Fs=np.eye(p)[:, [j]], feedback=j, threshold=0.0,
                         timer=_BankRecorder))
            for j, group in sorted(by.items())]


def _metrics(campaign, t, sig, i, f, S_i, timed, kw, estimated):
    """Metrics of run i of a simulated batch (internal)."""
    if "feedback" not in kw:
        return run_metrics(t, sig, i, f, S_i, grace=campaign.grace, estimated=estimated)
    from ..casestudy.triplex import FALSE_ALARM  # the bank's test as build_triplex configures it

    rec = None if timed is None else tuple(a[i] for a in timed.record())
    return isolation_run_metrics(t, sig, i, f, S_i, kw["feedback"], rec,
                                 grace=campaign.grace, target=FALSE_ALARM)


def isolation_run_metrics(timepts, signals, run, fault_signal, true_fault, faulty, record,
                          *, grace=0.0, burn_in=BANK_BURN_IN, target=math.nan):
    """The metrics of one run of an isolating bank (``uio-bank`` on ``triplex``).

    Parameters
    ----------
    timepts : ndarray, shape (T,)
    signals : ClosedLoopSignals
        A batch; ``run`` selects the row; ``shat`` (N, p, T) is the bank's estimate in
        sensor coordinates (``Fs_j shat_j`` of the isolated hypothesis j, zero while
        none is isolated).
    run : int
    fault_signal : FaultSignal
        Gives the ground-truth intervals.
    true_fault : ndarray, shape (1, T)
        The (equivalent additive) fault applied to sensor ``faulty``.
    faulty : int
        The faulty sensor.
    record : tuple or None
        ``(alarm (T,), isolated (T,), score (T,))`` of the bank in this run (as
        :func:`simulate_run` returns them); None for the loop without estimator
        (fault, detection and isolation metrics NaN).
    grace : float
        See :func:`sftc.metrics.false_alarm_rate`.
    burn_in : float
        Time (s) at the start excluded from the false-alarm rate.
    target : float
        The bank's false-alarm probability per sample, recorded as
        ``false_alarm_target``.

    Returns
    -------
    dict
        :data:`METRIC_FIELDS`, :data:`ISOLATION_FIELDS` and :data:`COUNT_FIELDS`.

    Notes
    -----
    ``fault_rmse`` / ``fault_max_error``: RMS and max over the record of the error of
    the bank's estimate in sensor coordinates, ``||shat_k - e_faulty s_k||`` (a wrong
    isolation counts twice: the fault missed on the faulty sensor, the estimate put on
    another). Detection metrics use the bank's ``alarm`` (its test at its configured
    false-alarm rate), not the threshold of (56); ``false_alarm_rate`` is measured on the
    fault-free time after ``burn_in``, ``grace`` after each interval excluded (alarm
    time per second = share of fault-free samples with an alarm, comparable with the
    per-sample ``false_alarm_target``), on ``fault_free_samples`` samples of which
    ``false_alarm_samples`` carry an alarm. Isolation (:func:`sftc.metrics.isolation_metrics`):
    ``isolated_correctly``, the hypothesis named most often while the fault is nonzero
    is the faulty sensor (per run); ``isolation_accuracy``, the share of the samples
    after the onset with a nonzero fault at which the bank names the faulty sensor;
    ``time_to_isolate``, s from the first onset to the first sample naming it (NaN if
    never).

    Examples
    --------
    >>> c = Campaign(configs=("triplex",), estimators=("uio-bank",), faults=("bias",),
    ...              seeds=1, t_final=1.0)
    >>> m = simulate_run(c, "triplex", "uio-bank", "bias", 0)["metrics"]
    >>> m["faulty_sensor"], m["isolated_correctly"], m["false_alarm_target"]
    (2, True, 0.001)
    """
    from .. import metrics
    from ..metrics import isolation_metrics

    ref, pos = signals.reference[run], signals.position[run]
    out = {"tracking_rmse": float(metrics.tracking_rms(timepts, ref, pos)),
           "tracking_max": float(metrics.tracking_max(timepts, ref, pos)),
           "faulty_sensor": int(faulty)}
    nan = dict.fromkeys(("fault_rmse", "fault_max_error", "detection_delay",
                         "false_alarm_rate", "missed_detection", "isolated_correctly",
                         "isolation_accuracy", "time_to_isolate", "false_alarm_target")
                        + COUNT_FIELDS, math.nan)
    if record is None:
        return {**nan, **out}
    alarm, isolated, _ = record
    s = np.asarray(true_fault, float).reshape(-1)
    truth = np.zeros_like(signals.shat[run])
    truth[faulty] = s
    err = np.sqrt(np.sum((signals.shat[run] - truth) ** 2, axis=0))
    intervals = [iv for iv in fault_signal.intervals if iv[0] <= timepts[-1] + 1e-9]
    onset = intervals[0][0] if intervals else math.nan
    late = timepts >= timepts[0] + burn_in
    out.update(
        fault_rmse=float(np.sqrt(np.mean(err ** 2))),
        fault_max_error=float(np.max(err)),
        detection_delay=(float(metrics.detection_delay(timepts, alarm, onset))
                         if intervals else math.nan),
        **_false_alarms(timepts[late], alarm[late], intervals, grace),
        missed_detection=(bool(metrics.missed_detection(timepts, alarm, intervals))
                          if intervals else math.nan),
        false_alarm_target=float(target))
    if intervals and np.any(s != 0):
        iso = isolation_metrics(timepts, isolated, s, faulty, onset)
        out.update({k: iso[k] for k in ("isolated_correctly", "isolation_accuracy",
                                        "time_to_isolate")})
    else:
        out.update(isolated_correctly=math.nan, isolation_accuracy=math.nan,
                   time_to_isolate=math.nan)
    return out


def simulate_run(campaign, config, estimator, fault, seed):
    """Re-simulate one run of a campaign (e.g. for plots); deterministic.

    Returns
    -------
    dict
        ``timepts``, ``signals`` (:class:`sftc.simulate.ClosedLoopSignals`, one run), ``fault``
        (:class:`sftc.faults.FaultSignal`), ``true_fault`` (q, T) and ``metrics``.

    Examples
    --------
    >>> c = Campaign(configs=("paper",), estimators=("uio",), faults=("bias",),
    ...              seeds=2, t_final=0.3, measurement_noise=0.0)
    >>> out = simulate_run(c, "paper", "uio", "bias", 0)
    >>> out["signals"].position.shape, out["true_fault"].shape
    ((1, 301), (1, 301))
    >>> out["metrics"]["fault_rmse"] < 1e-3
    True
    """
    if not isinstance(campaign, Campaign):
        raise TypeError(f"campaign must be a Campaign; found {type(campaign).__name__}")
    if estimator not in _FACTORIES:
        raise ValueError(f"estimator must be one of {', '.join(map(repr, _FACTORIES))}; "
                         f"found {estimator!r}")
    cfg = configuration(config, campaign.substeps)
    est = _FACTORIES[estimator](cfg, campaign)
    spec = campaign.fault_spec(fault)
    t, ref, drawn, failures = _signals(campaign, cfg, spec, (seed,))
    if failures:
        raise failures[0][1]
    [(group, kw)] = _groups(config, cfg, est, [(fault, *d) for d in drawn])
    _, _, f, dist, noise = group[0]
    sig, S, timed, errors = _simulate(campaign, cfg, est, t, ref, [f], dist[None],
                                      noise[None], **kw)
    if errors:
        raise errors[0][1]
    m = _metrics(campaign, t, sig, 0, f, S[0], timed, kw, est is not None)
    out = {"timepts": t, "signals": sig, "fault": f, "true_fault": S[0], "metrics": m}
    if isinstance(timed, _BankRecorder):
        alarm, isolated, score = timed.record()
        out.update(alarm=alarm[0], isolated=isolated[0], score=score[0])
    return out


def bank_records(campaign, config="triplex", fault=None, seeds=None):
    """Re-simulate the ``uio-bank`` runs of a campaign and return the bank's records.

    The runs are simulated as :func:`run_campaign` simulates them (one batch per faulty
    sensor, the same signals; a run's numbers do not depend on the other runs of its
    batch), so their metrics are the results' and their statistics those the results
    were computed from.

    Parameters
    ----------
    campaign : Campaign
    config : str
        An isolating configuration (``triplex``).
    fault : str, optional
        A fault name of the campaign (default the first).
    seeds : sequence of int, optional
        Default the campaign's seeds.

    Returns
    -------
    dict
        ``timepts`` (T,), ``seeds``, ``faulty`` (N,), ``score`` (N, T) (the bank score
        ``max_i g_i / h_i``; the bank alarms above 1), ``alarm`` (N, T), ``isolated``
        (N, T), ``intervals`` (one list of fault intervals per run) and ``metrics`` (one
        dict per run, :func:`isolation_run_metrics`).

    Examples
    --------
    >>> c = Campaign(configs=("triplex",), estimators=("uio-bank",), faults=("bias",),
    ...              seeds=2, t_final=1.0)
    >>> rec = bank_records(c)
    >>> rec["score"].shape, rec["faulty"].tolist()
    ((2, 1001), [2, 1])
    """
    if config not in ISOLATING_CONFIGS:
        raise ValueError(f"config must be among {', '.join(map(repr, ISOLATING_CONFIGS))}; "
                         f"found {config!r}")
    if not isinstance(campaign, Campaign):
        raise TypeError(f"campaign must be a Campaign; found {type(campaign).__name__}")
    fault = campaign.faults[0].name if fault is None else fault
    seeds = campaign.seeds if seeds is None else tuple(
        _nonneg_int("seeds[i]", s) for s in _seq("seeds", seeds))
    cfg = configuration(config, campaign.substeps)
    est = _FACTORIES["uio-bank"](cfg, campaign)
    t, ref, drawn, failures = _signals(campaign, cfg, campaign.fault_spec(fault), seeds)
    if failures:
        raise failures[0][1]
    rows = {}
    for group, kw in _groups(config, cfg, est, [(fault, *d) for d in drawn]):
        sig, S, timed, errors = _simulate(campaign, cfg, est, t, ref, [d[2] for d in group],
                                          np.stack([d[3] for d in group]),
                                          np.stack([d[4] for d in group]), **kw)
        if errors:
            raise next(iter(errors.values()))[1]
        alarm, isolated, score = timed.record()
        for i, d in enumerate(group):
            rows[d[1]] = (kw["feedback"], score[i], alarm[i], isolated[i], d[2].intervals,
                          _metrics(campaign, t, sig, i, d[2], S[i], timed, kw, True))
    order = [rows[s] for s in seeds]
    return {"timepts": t, "seeds": list(seeds),
            "faulty": np.array([r[0] for r in order]),
            "score": np.stack([r[1] for r in order]),
            "alarm": np.stack([r[2] for r in order]),
            "isolated": np.stack([r[3] for r in order]),
            "intervals": [list(r[4]) for r in order], "metrics": [r[5] for r in order]}


def estimator_cost(estimator, *, N=1, steps=2000, seed=0):
    """Time an estimator's batch interface alone (us/run/step).

    Feeds random measurements and inputs (seeded) to ``batch_correct`` and
    ``batch_advance`` for ``steps`` steps of ``N`` runs.

    Examples
    --------
    >>> import control as ct
    >>> from sftc.baselines import FaultEKF
    >>> ekf = FaultEKF(ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=1e-3), [[1.0], [0.0]],
    ...                noise_std=0.01, fault_rate=1.0)
    >>> estimator_cost(ekf, steps=50) > 0
    True
    """
    for attr in ("plant_C", "Fs", "batch_start", "batch_correct", "batch_advance"):
        if not hasattr(estimator, attr):
            raise TypeError("estimator must implement the batch interface (an estimator "
                            f"object such as FaultEKF, with {attr!r}); found "
                            f"{type(estimator).__name__}")
    as_int("N", N), as_int("steps", steps)
    rng = np.random.default_rng(_nonneg_int("seed", seed))
    nb = estimator.plant_C.shape[1] + np.asarray(estimator.Fs).shape[1]
    p = estimator.plant_C.shape[0]
    m = getattr(estimator, "ninputs", 1)
    Y = 1e-3 * rng.standard_normal((steps, N, p))
    U = 1e-3 * rng.standard_normal((steps, N, m))
    state = estimator.batch_start(N, np.zeros((N, nb)), Y[0])
    t0 = time.perf_counter()
    for k in range(steps):
        xhat = estimator.batch_correct(state, Y[k])
        state = estimator.batch_advance(state, xhat, Y[k], U[k])
    return 1e6 * (time.perf_counter() - t0) / (steps * N)
