"""The specification of a campaign: :class:`Campaign`, :class:`FaultSpec`, result fields.

Part of :mod:`sftc.campaign`, which re-exports the public names and documents the
constants.
"""

import hashlib
import json
import math
import zlib
from dataclasses import asdict, dataclass, field

import numpy as np

from ._estimators import (_FACTORIES, ESTIMATORS, ISOLATING_CONFIGS, ISOLATING_ESTIMATORS,
                          KALMAN_ENGINES)

# the fault library of :mod:`sftc.faults`, in the order of the tables
DEFAULT_FAULTS = ("paper", "bias", "ramp", "intermittent", "stuck_at", "gain", "noise_burst")

# per-run metrics, all reproducible from the seeds
METRIC_FIELDS = ("fault_rmse", "fault_max_error", "detection_delay", "false_alarm_rate",
                 "missed_detection", "tracking_rmse", "tracking_max")

# per-run fields of isolating estimators (``uio-bank`` on ``triplex``); NaN for the
# others, and absent from results files written before they existed (readers use
# ``r.get``)
ISOLATION_FIELDS = ("faulty_sensor", "isolated_correctly", "isolation_accuracy",
                    "time_to_isolate", "false_alarm_target")

# per-run fields that depend on the machine (excluded from reproducibility checks)
TIMING_FIELDS = ("us_per_step", "wall_s")

# per-run counts behind ``false_alarm_rate`` (:func:`sftc.metrics.false_alarm_counts`):
# the fault-free samples measured and those with an alarm; NaN where the rate is NaN
# for want of an estimator, absent from results files written before them (summaries
# then report no interval)
COUNT_FIELDS = ("fault_free_samples", "false_alarm_samples")

# every field of a run's result dict, in CSV column order
RESULT_FIELDS = (("config", "estimator", "fault", "seed", "campaign_key", "status", "error")
                 + METRIC_FIELDS + ("n_steps", "batch_size") + TIMING_FIELDS
                 + ISOLATION_FIELDS + COUNT_FIELDS)

# Limits checked when a Campaign is built (documented in sftc.campaign)
MAX_STEPS = 10_000_000
MAX_TASK_MEMORY = 4 * 2**30
MAX_SEEDS = 1_000_000
TASK_BYTES_PER_STEP = 512


@dataclass(frozen=True)
class FaultSpec:
    """A named fault of a campaign.

    Parameters
    ----------
    name : str
        Label in the results (unique within a campaign).
    kind : str or callable
        A key of :data:`sftc.faults.FAULTS`, or ``kind(timepts, seed, **params) ->
        FaultSignal`` (``seed`` is the run's int seed; the callable draws its own
        randomness from it). A callable must be importable by the workers.
    params : dict
        Parameters passed to the generator; they are never randomised.

    Examples
    --------
    >>> FaultSpec("big-bias", "bias", {"magnitude": 2.0}).describe()
    {'name': 'big-bias', 'kind': 'bias', 'params': {'magnitude': 2.0}}
    """

    name: str
    kind: object
    params: dict = field(default_factory=dict)

    def __post_init__(self):
        from ..faults import FAULTS

        if not isinstance(self.name, str) or not self.name:
            raise TypeError(f"FaultSpec name must be a non-empty str; found {self.name!r}")
        if isinstance(self.kind, str):
            if self.kind not in FAULTS:
                raise ValueError(f"FaultSpec kind must be one of {', '.join(map(repr, FAULTS))}"
                                 f" or a callable; found {self.kind!r}")
        elif not callable(self.kind):
            raise TypeError(f"FaultSpec kind must be a str or a callable; found "
                            f"{type(self.kind).__name__}")
        if not isinstance(self.params, dict):
            raise TypeError(f"FaultSpec params must be a dict; found "
                            f"{type(self.params).__name__}")
        object.__setattr__(self, "params", dict(self.params))

    def describe(self):
        """Plain, JSON-able description (a callable by its name).

        Examples
        --------
        >>> FaultSpec("b", "bias", {"magnitude": 1.0}).describe()["kind"]
        'bias'
        >>> import math
        >>> FaultSpec("c", math.sin).describe()["kind"]
        'math.sin'
        """
        kind = self.kind if isinstance(self.kind, str) else \
            f"{getattr(self.kind, '__module__', '?')}.{getattr(self.kind, '__qualname__', '?')}"
        return {"name": self.name, "kind": kind, "params": _plain(self.params)}


def _as_fault_spec(item):
    if isinstance(item, FaultSpec):
        return item
    if isinstance(item, str):
        return FaultSpec(item, item)
    raise TypeError(f"each fault must be a fault kind name (str) or a FaultSpec; found "
                    f"{type(item).__name__}")


@dataclass(frozen=True)
class Campaign:
    """The cross product of a comparative campaign and its parameters.

    The defaults are the default campaign of ``sftc benchmark`` and
    ``docs/results/benchmark.md``.

    Parameters
    ----------
    configs : sequence of str
        Names of :data:`sftc.casestudy.CONFIGURATIONS`.
    estimators : sequence of str
        Names of :data:`ESTIMATORS` (or registered with :func:`register_estimator`).
    faults : sequence of str or FaultSpec
        Fault kinds of :data:`sftc.faults.FAULTS` or :class:`FaultSpec`.
    seeds : int or sequence of int
        Seeds (an int ``n`` means ``range(n)``).
    t_final, dt : float
        Length (s) and sample time (s) of each run's scenario; ``t_final`` a multiple of
        ``dt``, and ``dt`` the sampling time of the configurations (1 ms).
    disturbance : bool
        The paper's input disturbance on.
    disturbance_amplitude : float
        Its amplitude a (``d = a U[0, 1)``).
    measurement_noise : float
        Std of white Gaussian noise on every sensor (units of y).
    threshold : float
        Threshold of (56).
    grace : float
        Time (s) after each fault interval excluded from the false-alarm rate.
    fault_rate : float
        Expected fault rate of change given to the Kalman tuning rule (units/s).
    randomize_faults : bool
        Draw onset, end and size of each library fault per seed (module docstring).
    batch_size : int
        Runs simulated in lock-step in one task (of one configuration and estimator; a
        task may span faults, see :meth:`tasks`). The loop's Python costs about 100 us per
        step of a batch without estimator (measure, PID, fault hook) and 20-200 us more
        with one, whatever the batch's size, against about 4 us per run and step for the
        physical MMP's stepper: the default 200 pays it over twice as many runs as 100
        did (a task of 200 runs of 4 s needs about 200 MB) and stays below the 256 runs
        from which the MMP stepper runs parallel (which oversubscribes the cores of a
        process pool).
    gap : str
        Gap policy of the paper's fault (58).
    substeps : int, optional
        Sub-steps of the physical MMP integrator per sample (None: the plant's default,
        4). The default 8 is what the uncompensated runs with gain and noise-burst
        faults need: there the pump saturates and the implicit integrator does not
        converge at 4 sub-steps (the run would be recorded as failed).
    filter_substeps : int, optional
        Sub-steps per sample of the model of the nonlinear-plant filters (``ekf-nl``,
        ``ukf-nl``; :class:`sftc.baselines.MMPFilterModel`): default 1, one SDIRK2 step
        per sample as a real-time filter would take it; None: the plant's
        ``substeps``, which makes the filter's model bitwise the simulation.
    kalman : {"batched", "filterpy"}
        Implementation of the Kalman baselines (``ekf``, ``ukf``, ``ekf-nl``,
        ``ukf-nl``): sftc's batched equations (:mod:`sftc.baselines.batched`, the same
        numbers as filterpy's to 1e-9) or filterpy's own objects, one per run.

    Raises
    ------
    ValueError, TypeError
        Naming the field, before any run: unknown names, an empty ``configs``,
        ``estimators`` or ``faults``, more than :data:`MAX_SEEDS` seeds, a flag
        (``disturbance``, ``randomize_faults``) that is not a bool, a numeric field
        that is not finite or out of range, ``substeps < 1`` or ``filter_substeps < 1``,
        ``dt`` other than the configurations' sampling time, more than :data:`MAX_STEPS` samples per run or a task needing
        more than :data:`MAX_TASK_MEMORY` (``t_final``, ``dt``, ``batch_size``), a
        library fault that cannot be drawn on the grid (its window holds no sample,
        unknown or bad parameters; the first seed's fault is drawn up front).

    See Also
    --------
    run_campaign : Run it.
    FaultSpec : One fault of the library, randomised per seed.

    Examples
    --------
    >>> c = Campaign(configs=("paper",), estimators=("uio", "none"), faults=("bias",),
    ...              seeds=3, t_final=0.5)
    >>> len(c.runs()), len(c.tasks()), c.seeds
    (6, 2, (0, 1, 2))
    >>> c.key("bias") == Campaign(configs=("paper",), seeds=5, t_final=0.5).key("bias")
    True
    >>> c.key("bias") == Campaign(configs=("paper",), seeds=3, t_final=1.0).key("bias")
    False
    """

    configs: tuple = ("dual-sensor", "paper")
    estimators: tuple = ESTIMATORS
    faults: tuple = DEFAULT_FAULTS
    seeds: tuple = tuple(range(100))
    t_final: float = 4.0
    dt: float = 1e-3
    disturbance: bool = True
    disturbance_amplitude: float = 0.0045
    measurement_noise: float = 0.002
    threshold: float = 0.05
    grace: float = 0.1
    fault_rate: float = 7.5
    randomize_faults: bool = True
    batch_size: int = 200
    gap: str = "zero"
    substeps: object = 8
    filter_substeps: object = 1
    kalman: str = "batched"

    def __post_init__(self):
        from ..casestudy import CONFIGURATIONS
        from ..casestudy.scenario import Scenario

        configs = _names("configs", self.configs)
        bad = [c for c in configs if c not in CONFIGURATIONS]
        if bad:
            raise ValueError(f"configs must be among {', '.join(map(repr, CONFIGURATIONS))}; "
                             f"found {', '.join(map(repr, bad))}")
        estimators = _names("estimators", self.estimators)
        bad = [e for e in estimators if e not in _FACTORIES]
        if bad:
            raise ValueError(f"estimators must be among {', '.join(map(repr, _FACTORIES))}; "
                             f"found {', '.join(map(repr, bad))}")
        # triplex: an unknown faulty sensor, isolated by a bank; the estimators of one
        # known fault channel cannot run there, and the bank runs nowhere else
        iso = [c for c in configs if c in ISOLATING_CONFIGS]
        if iso:
            bad = [e for e in estimators if e not in ISOLATING_ESTIMATORS]
            if bad:
                raise ValueError(
                    f"estimators on configs {', '.join(map(repr, iso))} must be among "
                    f"{', '.join(map(repr, ISOLATING_ESTIMATORS))} (the faulty sensor is "
                    f"unknown there); found {', '.join(map(repr, bad))}")
        if "uio-bank" in estimators:
            bad = [c for c in configs if c not in ISOLATING_CONFIGS]
            if bad:
                raise ValueError(
                    f"configs with estimator 'uio-bank' must be among "
                    f"{', '.join(map(repr, ISOLATING_CONFIGS))} (the bank needs one sensor "
                    f"per hypothesis); found {', '.join(map(repr, bad))}")
        if self.kalman not in KALMAN_ENGINES:
            raise ValueError(f"kalman must be one of {', '.join(map(repr, KALMAN_ENGINES))}; "
                             f"found {self.kalman!r}")
        faults = tuple(_as_fault_spec(f) for f in _seq("faults", self.faults))
        if not faults:
            raise ValueError("faults must be a non-empty sequence of fault kinds or "
                             "FaultSpec; found an empty sequence")
        names = [f.name for f in faults]
        if len(set(names)) != len(names):
            raise ValueError(f"fault names must be unique; found {names}")
        seeds = self.seeds
        if isinstance(seeds, (int, np.integer)) and not isinstance(seeds, bool):
            seeds = range(int(seeds))
        if hasattr(seeds, "__len__") and len(seeds) > MAX_SEEDS:
            raise ValueError(f"seeds must hold at most {MAX_SEEDS:,} seeds "
                             f"(sftc.campaign.MAX_SEEDS); found {len(seeds):,}")
        seeds = tuple(_seq("seeds", seeds))
        for s in seeds:
            if isinstance(s, bool) or not isinstance(s, (int, np.integer)) or s < 0:
                raise ValueError(f"seeds must be non-negative ints; found {s!r}")
        seeds = tuple(int(s) for s in seeds)
        if len(set(seeds)) != len(seeds) or not seeds:
            raise ValueError(f"seeds must be unique and non-empty; found {len(seeds)} seeds "
                             f"with {len(seeds) - len(set(seeds))} duplicates")
        if isinstance(self.batch_size, bool) or not isinstance(self.batch_size, (int, np.integer)) \
                or self.batch_size < 1:
            raise ValueError(f"batch_size must be a positive int; found {self.batch_size!r}")
        for name in ("threshold", "grace", "fault_rate"):
            val = getattr(self, name)
            want = "positive" if name == "fault_rate" else "non-negative"
            if isinstance(val, bool) or not isinstance(val, (int, float)) or not \
                    math.isfinite(val) or val < 0 or (name == "fault_rate" and val == 0):
                raise ValueError(f"{name} must be a finite {want} number; found {val!r}")
        for name in ("disturbance", "randomize_faults"):
            val = getattr(self, name)
            if not isinstance(val, (bool, np.bool_)):
                raise TypeError(f"{name} must be a bool (True or False); found {val!r}")
        from .._validate import check_substeps

        check_substeps(self.substeps)
        try:
            check_substeps(self.filter_substeps)
        except ValueError:
            raise ValueError("filter_substeps must be None (the plant's substeps) or an int "
                             f">= 1; found {self.filter_substeps!r}") from None
        # let Scenario check dt, t_final (finite, positive, t_final a multiple of dt), gap,
        # amplitude, noise
        Scenario(dt=self.dt, t_final=self.t_final, gap=self.gap,
                 disturbance=bool(self.disturbance),
                 disturbance_amplitude=self.disturbance_amplitude,
                 measurement_noise=self.measurement_noise)
        for name, value in (("configs", configs), ("estimators", estimators),
                            ("faults", faults), ("seeds", seeds),
                            ("batch_size", int(self.batch_size)),
                            ("disturbance", bool(self.disturbance)),
                            ("randomize_faults", bool(self.randomize_faults))):
            object.__setattr__(self, name, value)
        self._check_grid()
        self._check_faults()

    @property
    def n_steps(self):
        """Samples of one run, ``t_final / dt + 1``.

        Examples
        --------
        >>> Campaign(configs=("paper",), faults=("bias",), seeds=1, t_final=0.3).n_steps
        301
        """
        return int(round(float(self.t_final) / float(self.dt))) + 1

    def task_memory(self):
        """Memory [bytes] one task needs, as estimated against :data:`MAX_TASK_MEMORY`.

        The runs of the largest task of :meth:`tasks` (at most ``batch_size`` of the
        faults x seeds of a configuration and estimator) ``* n_steps *
        TASK_BYTES_PER_STEP``.

        Examples
        --------
        >>> c = Campaign(configs=("paper",), faults=("bias",), seeds=100, t_final=4.0)
        >>> round(c.task_memory() / 2**20)    # MiB: 100 runs x 4001 samples x 512 B
        195
        """
        return self._task_runs() * self.n_steps * TASK_BYTES_PER_STEP

    def _task_runs(self):
        """Runs of the largest task (internal; as :meth:`tasks` cuts them)."""
        cuts = self._cuts(len(self.faults) * len(self.seeds))
        return max(b - a for a, b in zip(cuts, cuts[1:]))

    def _cuts(self, n):
        """Where :meth:`tasks` cuts ``n`` runs: the fewest pieces of at most
        ``batch_size``, of sizes within one of each other (internal)."""
        k = -(-n // self.batch_size)
        size, extra = divmod(n, k)
        return [i * size + min(i, extra) for i in range(k + 1)]

    def _check_grid(self):
        """dt against the configurations; samples and memory against the limits."""
        from ..plants.mmp import PAPER_TS

        dt, t_final = float(self.dt), float(self.t_final)
        if abs(dt - PAPER_TS) > 1e-9 * PAPER_TS:
            raise ValueError(
                f"dt must be {PAPER_TS:g} s, the sampling time of the case-study "
                "configurations (plant, observer and PID of each are discrete at the "
                f"paper's Ts, sftc.plants.mmp.PAPER_TS); found dt={self.dt!r}")
        n = self.n_steps
        if n > MAX_STEPS:
            raise ValueError(
                f"t_final / dt = {t_final:g} s / {dt:g} s gives {n:,} samples per run, "
                f"above the limit of {MAX_STEPS:,} (sftc.campaign.MAX_STEPS); shorten "
                "t_final")
        need = self.task_memory()
        if need > MAX_TASK_MEMORY:
            runs = self._task_runs()
            raise ValueError(
                f"a task of {runs} runs x {n:,} samples (t_final / dt = {t_final:g} s / "
                f"{dt:g} s) needs about {need / 2**30:.3g} GiB at {TASK_BYTES_PER_STEP} "
                f"bytes per run and sample, above the limit of "
                f"{MAX_TASK_MEMORY / 2**30:g} GiB (sftc.campaign.MAX_TASK_MEMORY); "
                "lower batch_size or t_final")

    def _check_faults(self):
        """Every library fault can be drawn on the grid: the first seed's is drawn up
        front; the other seeds differ only in the randomised onset, end and size, and
        the shortest randomised window must hold a sample."""
        timepts = self.scenario(self.seeds[0]).timepts
        span = float(timepts[-1] - timepts[0])
        for i, spec in enumerate(self.faults):
            if callable(spec.kind):
                continue  # user generators are not run up front
            where = (f"faults[{i}] ({spec.name!r}, kind {spec.kind!r}) on the campaign's "
                     f"grid (t_final = {self.t_final:g} s, dt = {self.dt:g} s)")
            randomised = self.randomize_faults and spec.kind != "paper" and not \
                {"t_on", "t_off"} <= set(spec.params)
            # the shortest window the randomisation draws is [0.25, 0.6) of the span
            if randomised and 0.35 * span < float(self.dt):
                raise ValueError(
                    f"{where}: the randomised fault windows are as short as 0.35 t_final "
                    f"= {0.35 * span:.3g} s, less than dt; lengthen t_final or set t_on "
                    "and t_off in the fault's params")
            try:
                _draw_fault(self, spec, self.seeds[0], timepts)
            except (TypeError, ValueError) as exc:
                raise type(exc)(f"{where}: {exc}") from None

    def params(self):
        """The parameters every run depends on, as a plain dict.

        Everything but ``configs``, ``estimators``, ``faults`` and ``seeds``; the fault
        definitions are listed under ``"faults"``.

        Examples
        --------
        >>> c = Campaign(configs=("paper",), estimators=("uio",), faults=("bias",),
        ...              seeds=2, t_final=0.3, measurement_noise=0.0)
        >>> p = c.params()
        >>> p["t_final"], p["faults"]
        (0.3, [{'name': 'bias', 'kind': 'bias', 'params': {}}])
        """
        d = {k: v for k, v in asdict(self).items()
             if k not in ("configs", "estimators", "faults", "seeds")}
        d["faults"] = [f.describe() for f in self.faults]
        return _plain(d)

    def key(self, fault=None):
        """Stable hash (16 hex digits) of one fault's run parameters.

        It covers :meth:`params` except the list of faults, plus the definition of
        ``fault`` (a name) when given. Every result stores ``key(its fault)`` as
        ``campaign_key``: adding seeds, configurations, estimators or other faults to a
        campaign leaves the keys of existing runs unchanged; changing any parameter
        they depend on changes them.

        Examples
        --------
        >>> c = Campaign(configs=("paper",), estimators=("uio",), faults=("bias",),
        ...              seeds=2, t_final=0.3, measurement_noise=0.0)
        >>> len(c.key("bias")), c.key("bias") == c.key()
        (16, False)
        """
        d = self.params()
        del d["faults"]
        if fault is not None:
            d["fault"] = self.fault_spec(fault).describe()
        text = json.dumps(d, sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def scenario(self, seed):
        """The :class:`sftc.casestudy.scenario.Scenario` of one seed.

        Examples
        --------
        >>> c = Campaign(configs=("paper",), estimators=("uio",), faults=("bias",),
        ...              seeds=2, t_final=0.3, measurement_noise=0.0)
        >>> c.scenario(1).timepts.shape
        (301,)
        """
        from ..casestudy.scenario import Scenario

        return Scenario(dt=self.dt, t_final=self.t_final, gap=self.gap,
                        disturbance=self.disturbance,
                        disturbance_amplitude=self.disturbance_amplitude, seed=seed,
                        measurement_noise=self.measurement_noise)

    def fault_spec(self, name):
        """The :class:`FaultSpec` called ``name``.

        Examples
        --------
        >>> c = Campaign(configs=("paper",), estimators=("uio",), faults=("bias",),
        ...              seeds=2, t_final=0.3, measurement_noise=0.0)
        >>> c.fault_spec("bias").kind
        'bias'
        """
        for f in self.faults:
            if f.name == name:
                return f
        raise ValueError(f"fault must be one of {', '.join(f.name for f in self.faults)}; "
                         f"found {name!r}")

    def runs(self):
        """Every run's ``(config, estimator, fault, seed)``, in result order.

        Examples
        --------
        >>> c = Campaign(configs=("paper",), estimators=("uio",), faults=("bias",),
        ...              seeds=2, t_final=0.3, measurement_noise=0.0)
        >>> c.runs()
        [('paper', 'uio', 'bias', 0), ('paper', 'uio', 'bias', 1)]
        """
        return [(c, e, f.name, s) for c in self.configs for e in self.estimators
                for f in self.faults for s in self.seeds]

    def tasks(self):
        """The units of work, ``(config, estimator, runs)``, ``runs`` a tuple of ``(fault,
        seed)``.

        The runs of one (configuration, estimator), in the order of :meth:`runs`, cut into
        the fewest tasks of at most ``batch_size``, of sizes that differ by at most one.
        A task may span faults: the runs of a batch advance in lock-step whatever their
        fault, and the fewer the batches, the less the per-step overhead of the loop. A
        run's numbers do not depend on the other runs of its batch (but in a batch of
        one run, see :mod:`sftc.campaign`).

        Examples
        --------
        >>> c = Campaign(configs=("paper",), estimators=("uio",), faults=("bias",),
        ...              seeds=2, t_final=0.3, measurement_noise=0.0)
        >>> c.tasks()
        [('paper', 'uio', (('bias', 0), ('bias', 1)))]
        >>> c = Campaign(configs=("paper",), estimators=("uio",), faults=("bias", "ramp"),
        ...              seeds=3, t_final=0.3, batch_size=4)
        >>> [len(t[2]) for t in c.tasks()], c.tasks()[0][2][-1]
        ([3, 3], ('bias', 2))
        """
        pairs = [(f.name, s) for f in self.faults for s in self.seeds]
        cuts = self._cuts(len(pairs))
        return [(c, e, tuple(pairs[a:b])) for c in self.configs for e in self.estimators
                for a, b in zip(cuts, cuts[1:])]


def _seq(name, value):
    if isinstance(value, (str, bytes)) or not hasattr(value, "__iter__"):
        raise TypeError(f"{name} must be a sequence; found {type(value).__name__}")
    return list(value)


def _names(name, value):
    items = _seq(name, value)
    if not items or not all(isinstance(v, str) for v in items):
        raise ValueError(f"{name} must be a non-empty sequence of names; found {value!r}")
    if len(set(items)) != len(items):
        raise ValueError(f"{name} must not repeat names; found {items}")
    return tuple(items)


def _plain(obj):
    """JSON-able copy: lists, Python scalars, inf kept (internal)."""
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    return obj


def _draw_fault(campaign, spec, seed, timepts):
    """The FaultSignal of one run (internal; see the module docstring)."""
    from ..faults import default_params, make_fault

    if callable(spec.kind):
        return spec.kind(timepts, seed=seed, **spec.params)
    kind = spec.kind
    entropy = zlib.crc32(spec.name.encode())
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(2, entropy)))
    params = dict(spec.params)
    if campaign.randomize_faults and kind != "paper":
        t0, span = float(timepts[0]), float(timepts[-1] - timepts[0])
        default = default_params(kind, timepts)
        draw = {"t_on": t0 + span * rng.uniform(0.15, 0.25),
                "t_off": t0 + span * rng.uniform(0.6, 0.75)}
        c = rng.uniform(0.5, 1.5)
        sign = 1.0 if rng.random() < 0.5 else -1.0
        if "magnitude" in default:
            draw["magnitude"] = sign * c * default["magnitude"]
        if "slope" in default:
            draw["slope"] = sign * c * default["slope"]
        if "factor" in default:
            draw["factor"] = 1.0 + c * (default["factor"] - 1.0)
        if "std" in default:
            draw["std"] = c * default["std"]
        allowed = set(default) | {"t_on", "t_off"}
        if kind == "ramp":  # keep the drift reaching c * its default at t_off
            draw["slope"] = sign * c * 1.0 / max(draw["t_off"] - draw["t_on"], 1e-12)
        for name, value in draw.items():
            if name in allowed and name not in params:
                params[name] = value
    return make_fault(kind, timepts, seed=rng, **params)
