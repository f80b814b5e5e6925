"""Comparative Monte Carlo campaigns: configurations x estimators x faults x seeds.

A :class:`Campaign` describes the cross product; :func:`run_campaign` simulates every run
of it in the closed loop of :func:`sftc.simulate.simulate_closed_loop` (PID of the paper,
residual ``y - C xhat``, threshold and compensation (56)) and returns one plain ``dict``
per run (:data:`RESULT_FIELDS`), keyed by configuration, estimator, fault, seed and the
campaign's parameters (:func:`run_key`).

Estimators (:data:`ESTIMATORS`)
    ``uio``: the configuration's observer (certified UIO for ``dual-sensor``, the paper's
    uncertified one for ``paper``); ``ekf`` / ``ukf``: :class:`sftc.baselines.FaultEKF` /
    :class:`~sftc.baselines.FaultUKF` on the same model, tuned by the rule of
    :func:`sftc.baselines.kalman_tuning` from the campaign's noise and disturbance levels
    and ``fault_rate``; ``ekf-nl`` / ``ukf-nl``: the same filters on the model of the
    simulated plant (:meth:`sftc.baselines.FaultEKF.from_plant`: the physical MMP's
    stepper for ``dual-sensor`` and ``paper-mismatch``; the paper's linear model, i.e.
    the ``ekf`` / ``ukf`` filter, for ``paper``); ``none``: the loop without estimator
    and compensation (reference). The Kalman filters of a task run batched
    (``Campaign.kalman = "batched"``, :mod:`sftc.baselines.batched`) or as filterpy
    objects, one per run (``"filterpy"``); both give the same metrics.

Execution
    The runs of one (configuration, estimator), every fault and seed, are cut into the
    fewest tasks of at most ``batch_size`` runs (:meth:`Campaign.tasks`, sizes within
    one of each other); a task simulates its runs in lock-step, whatever their faults
    (vectorised: one numpy operation per signal and step for the UIO, ``none`` and the
    batched Kalman filters; with ``kalman="filterpy"`` the EKF/UKF hold one filterpy
    object per run). Additive faults enter through ``fault``, stuck-at and gain faults
    through the :class:`SensorFaultInjector` hook, composed in one batch (the additive
    runs computed exactly as in a batch of their own). Tasks run in-process, or on any ``concurrent.futures.Executor``
    (``ProcessPoolExecutor``, Dask's ``Client(...).get_executor()``). The partition into
    tasks depends only on the campaign, and every random signal only on (seed, fault),
    so the numbers are identical whatever the executor.

Random streams (common random numbers: same signals for a given seed and fault)
    Every estimator and configuration sees the same signals: disturbance ``Scenario(seed=seed).disturbance_signal()``; measurement noise
    ``Scenario(seed=seed).noise(n_runs=p)`` (row i = sensor i); fault randomness
    ``SeedSequence(seed, spawn_key=(2, crc32(fault name)))``.

Isolating configurations (``triplex``)
    Three position sensors, the faulty one unknown to the estimator: in run ``seed`` the
    fault lands on sensor :func:`faulty_sensor` ``(seed)`` (the rule of ``sftc
    reproduce triplex``), the PID feeds that sensor back, and a task simulates one
    batch per faulty sensor. The bank's chi2 test (bank false-alarm probability
    :data:`sftc.casestudy.triplex.FALSE_ALARM` per sample) decides; its fault estimate is zero
    while no hypothesis is isolated, so the threshold of (56) is 0 there. Metrics:
    :func:`isolation_run_metrics` (:data:`ISOLATION_FIELDS`: ``isolation_accuracy``,
    ``time_to_isolate``, ``false_alarm_target`` next to the measured
    ``false_alarm_rate`` and its :data:`COUNT_FIELDS`); :func:`bank_records`
    re-simulates the runs for the ROC of ``sftc.benchmark.bank_roc``.

Randomised faults (``randomize_faults=True``), for the library kinds other than
``paper``, and only for parameters the fault spec does not set: onset
``t0 + span U[0.15, 0.25]``, end ``t0 + span U[0.6, 0.75]``, size ``c = U[0.5, 1.5]``
times the default (magnitude and slope also get a random sign; gain factor
``1 + c (factor - 1)``; noise-burst std ``c std``).

Failures
    A run that raises (fault generation, the plant's step) or whose signals become
    non-finite is recorded with ``status="failed"``, its error text and seed; the other
    runs of its batch go on (a run whose plant step raises is stopped, its state frozen).
    When a batch
    raises anyway (e.g. in an estimator), its two halves are re-run, recursively, so
    that only the offending runs fail. A task lost by the executor is recorded as failed
    for all its runs. The campaign always finishes. The numbers of a run do not depend
    on the executor, nor on the other runs of its batch (tested bitwise: faults, seeds
    and batch sizes of two runs or more), with one exception: a batch of a single run,
    whose matrix products numpy computes with another BLAS routine, gives numbers that
    differ at rounding level. ``batch_size`` is part of the campaign key.
    With ``run_timeout`` a task of n runs has ``run_timeout * n`` seconds of
    simulation, checked between steps (``_GuardedPlant``); past it, its runs are
    recorded with ``status="timeout"``.

Durable campaigns
    ``run_campaign(..., results=FILE)`` appends the runs of every finished task to a
    JSON Lines file (:mod:`sftc.results`), fsync'ed; ``resume=True`` skips the tasks
    whose runs are all in the file and re-runs the others whole, so that a campaign
    killed and resumed gives the results of an uninterrupted one, but
    :data:`TIMING_FIELDS`. Campaign files (TOML): :func:`load_campaign`.

Non-additive faults (stuck-at, gain) depend on the true measurement, which exists only
inside the simulation loop. They are applied exactly, per step, by
:class:`SensorFaultInjector` through the ``sensor_fault`` hook of
:func:`sftc.simulate.simulate_closed_loop`: at step k it gets the healthy noisy
measurement and returns the faulty one; the recorded fault is the equivalent additive
fault ``y_faulty - y_healthy``. No pre-computed fault-free trajectory is used.

Timing
    ``us_per_step`` is the estimator's own time (``batch_correct`` + ``batch_advance``,
    ``time.perf_counter``) per run per step, within the task's batch: for the vectorised
    UIO it is the batch's time divided by its size. :func:`estimator_cost` measures one
    run alone. Timings are the only fields that are not reproducible
    (:data:`TIMING_FIELDS`).

Layout
    The package is split by concern; every public name is re-exported here, so that
    ``sftc.campaign.X`` is the one path to use. ``_spec`` (:class:`Campaign`,
    :class:`FaultSpec`, the result fields), ``_estimators`` (the estimator registry, how
    to add an estimator, :func:`register_estimator`), ``_evaluate`` (one batch in the
    closed loop, :func:`run_metrics`, :func:`simulate_run`, :func:`estimator_cost`),
    ``_execute`` (:func:`run_campaign`: tasks in-process or on an executor, time
    budgets, results files), ``_guard`` (:class:`RunTimeout`, isolation of failing
    runs), ``_injector`` (:class:`SensorFaultInjector`, the ``sensor_fault`` hook),
    ``_report`` (summaries, tables, writers, :class:`CampaignResults`).
"""

from ..results import run_key
from . import _estimators, _spec
from ._estimators import _FACTORIES, make_estimator, register_estimator  # noqa: F401
from ._evaluate import (configuration, _draw_fault, estimator_cost,  # noqa: F401
                        bank_records, faulty_sensor, isolation_run_metrics, run_metrics,
                        simulate_run)
from ._execute import run_campaign
from ._file import CampaignFileError, campaign_from_dict, load_campaign
from ._injector import SensorFaultInjector
from ._guard import RunTimeout, _GuardedPlant  # noqa: F401  (_GuardedPlant: internal)
from ._report import (CampaignResults, isolation_table, markdown_table,
                      pooled_false_alarms, read_csv, summarize, to_dataframe, write_csv,
                      write_json)
from ._spec import Campaign, FaultSpec

__all__ = [
    "Campaign",
    "FaultSpec",
    "ESTIMATORS",
    "DEFAULT_FAULTS",
    "RESULT_FIELDS",
    "METRIC_FIELDS",
    "TIMING_FIELDS",
    "ISOLATION_FIELDS",
    "COUNT_FIELDS",
    "SensorFaultInjector",
    "run_campaign",
    "simulate_run",
    "run_metrics",
    "isolation_run_metrics",
    "bank_records",
    "faulty_sensor",
    "run_key",
    "summarize",
    "pooled_false_alarms",
    "markdown_table",
    "isolation_table",
    "write_csv",
    "read_csv",
    "write_json",
    "to_dataframe",
    "estimator_cost",
    "register_estimator",
    "load_campaign",
    "campaign_from_dict",
    "CampaignFileError",
    "make_estimator",
    "configuration",
    "RunTimeout",
    "CampaignResults",
    "MAX_STEPS",
    "MAX_TASK_MEMORY",
    "MAX_SEEDS",
    "TASK_BYTES_PER_STEP",
]

# The public constants, with the doc comments Sphinx reads from this module.

#: estimators known to :func:`run_campaign` (extend with :func:`register_estimator`)
ESTIMATORS = _estimators.ESTIMATORS
#: the fault library of :mod:`sftc.faults`, in the order of the tables
DEFAULT_FAULTS = _spec.DEFAULT_FAULTS
#: per-run metrics, all reproducible from the seeds
METRIC_FIELDS = _spec.METRIC_FIELDS
#: per-run fields that depend on the machine (excluded from reproducibility checks)
TIMING_FIELDS = _spec.TIMING_FIELDS
#: per-run fields of isolating estimators (``uio-bank`` on ``triplex``): NaN for the
#: others, absent from results files written before they existed
ISOLATION_FIELDS = _spec.ISOLATION_FIELDS
#: per-run counts behind ``false_alarm_rate`` (:func:`sftc.metrics.false_alarm_counts`,
#: the same samples): ``fault_free_samples`` n and ``false_alarm_samples`` k, so that on
#: the campaign's uniform grid the rate is k / n; NaN where the rate is NaN for want of
#: an estimator, absent from results files written before them (the summaries then give
#: no interval)
COUNT_FIELDS = _spec.COUNT_FIELDS
#: every field of a run's result dict, in CSV column order
RESULT_FIELDS = _spec.RESULT_FIELDS
#: largest number of samples of one run (``t_final / dt + 1``), checked when a
#: :class:`Campaign` is built
MAX_STEPS = _spec.MAX_STEPS
#: largest memory one task may need [bytes] (4 GiB), checked when a :class:`Campaign` is
#: built: the runs of the largest task (:meth:`Campaign.tasks`) ``* (t_final / dt + 1) *
#: TASK_BYTES_PER_STEP``
MAX_TASK_MEMORY = _spec.MAX_TASK_MEMORY
#: largest number of seeds of a :class:`Campaign` (checked when it is built: a typo such
#: as ``seeds=10**9`` would otherwise build a billion-run campaign)
MAX_SEEDS = _spec.MAX_SEEDS
#: the memory a task needs per run and sample [bytes], as the limit counts it: the
#: measured peak is at most 235 B (``tracemalloc`` over one task of 20 runs x 2001
#: samples, dual-sensor with the physical plant: 235 B uio or ekf, 221 B ekf-nl or
#: ukf-nl; 179 B for paper), doubled for estimators with more states
TASK_BYTES_PER_STEP = _spec.TASK_BYTES_PER_STEP
