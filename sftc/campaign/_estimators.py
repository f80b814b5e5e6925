"""The estimator registry of campaigns: names -> factories.

A factory is ``factory(configuration, campaign) -> estimator or None``: it gets the
case-study configuration (:func:`sftc.casestudy.build_configuration`: ``plant``,
``observer``, ``Fs``, ...) and the :class:`~sftc.campaign.Campaign` (noise and
disturbance levels, ``fault_rate``, ...), and returns an object with the batch interface
of :func:`sftc.simulate.simulate_closed_loop` (``batch_start``, ``batch_correct``,
``batch_advance``), or None for the loop without estimator (``none``).

How to add an estimator
    - In the library: write the factory here and add it to ``_FACTORIES`` under its
      name, and the name to :data:`ESTIMATORS` if ``sftc benchmark`` should run it by
      default (``--estimators`` accepts every name of ``_FACTORIES``). Import heavy
      dependencies inside the factory, not at module level (``import sftc`` and
      ``sftc --help`` stay light). A factory that needs a campaign option (say a
      choice of back-end) reads it from the campaign: add the field to
      :class:`~sftc.campaign.Campaign` (checked in its ``__post_init__``, part of
      :meth:`~sftc.campaign.Campaign.params` and so of every run's ``campaign_key``),
      the key to :func:`sftc.campaign.load_campaign` and the option to :mod:`sftc.benchmark`.
      Several names may share one parameterised factory (``_kalman(cls_name)`` below).
    - From user code: :func:`register_estimator` (per process; with a process or Dask
      executor the workers must register it too, e.g. at import of the module that
      defines the factory).
"""

import math

from ..baselines.kalman import ENGINES
from ..baselines.tuning import DEFAULT_RESOLUTION

#: estimators known to :func:`run_campaign` (extend with :func:`register_estimator`)
ESTIMATORS = ("uio", "ekf", "ukf", "ekf-nl", "ukf-nl", "none")

#: implementations of the Kalman baselines (``Campaign.kalman``, ``sftc benchmark
#: --kalman``): sftc's batched equations or filterpy's own objects, one per run
KALMAN_ENGINES = ENGINES


def _uio(cfg, campaign):
    return cfg.observer


def _kalman(cls_name):
    def factory(cfg, campaign):
        from .. import baselines

        cls = getattr(baselines, cls_name)
        obs = cfg.observer
        # the paper's observer was designed without Dd; its LinearPlant is the model
        # itself and carries it (used only when the descriptor has none)
        Dd = getattr(cfg.plant, "Dd", None)
        drms = campaign.disturbance_amplitude / math.sqrt(3.0) if campaign.disturbance else 0.0
        return cls.from_observer(obs, Dd=Dd, noise_std=campaign.measurement_noise,
                                 disturbance_rms=drms, fault_rate=campaign.fault_rate,
                                 resolution=DEFAULT_RESOLUTION,  # the case study's, mm
                                 engine=campaign.kalman, name=cls_name)
    return factory


def _kalman_plant(cls_name):
    """EKF/UKF on the model of the plant the configuration simulates (``ekf-nl``, ...).

    On the physical MMP (``dual-sensor``, ``paper-mismatch``) the transition is the
    plant's stepper with ``campaign.filter_substeps`` sub-steps per sample
    (:class:`sftc.baselines.physical.MMPFilterModel`); on ``paper``,
    whose plant is the paper's linear model, that linear model: the same filter as
    ``ekf`` / ``ukf`` there.
    """
    def factory(cfg, campaign):
        from .. import baselines

        cls = getattr(baselines, cls_name)
        drms = campaign.disturbance_amplitude / math.sqrt(3.0) if campaign.disturbance else 0.0
        return cls.from_plant(cfg.plant, cfg.Fs, substeps=campaign.filter_substeps,
                              noise_std=campaign.measurement_noise,
                              disturbance_rms=drms, fault_rate=campaign.fault_rate,
                              resolution=DEFAULT_RESOLUTION,  # the case study's, mm
                              engine=campaign.kalman, name=f"{cls_name} (plant model)")
    return factory


def _none(cfg, campaign):
    return None


def _uio_bank(cfg, campaign):
    """The configuration's :class:`sftc.UIOBank` (``triplex``), its test as configured
    there (chi2 at the bank false-alarm rate :data:`sftc.casestudy.triplex.FALSE_ALARM` on the
    sensors' noise model)."""
    from ..bank import UIOBank

    if not isinstance(cfg.observer, UIOBank):
        raise ValueError(f"estimator 'uio-bank' needs a configuration whose observer is a "
                         f"UIOBank (triplex); found {type(cfg.observer).__name__} in "
                         f"{cfg.name!r}")
    return cfg.observer


_FACTORIES = {"uio": _uio, "ekf": _kalman("FaultEKF"), "ukf": _kalman("FaultUKF"),
              "ekf-nl": _kalman_plant("FaultEKF"), "ukf-nl": _kalman_plant("FaultUKF"),
              "none": _none, "uio-bank": _uio_bank}

#: configurations whose observer is a bank isolating the faulty sensor, and the
#: estimators campaigns run on them (the others estimate one known fault channel)
ISOLATING_CONFIGS = ("triplex",)
ISOLATING_ESTIMATORS = ("uio-bank", "none")


def make_estimator(name, configuration, campaign):
    """The estimator registered as ``name`` for one configuration of a campaign.

    ``None`` for ``"none"`` (the loop without an estimator).

    Examples
    --------
    >>> from sftc.campaign import Campaign, configuration
    >>> make_estimator("none", configuration("paper"), Campaign()) is None
    True
    """
    if name not in _FACTORIES:
        raise ValueError(f"estimator must be one of {', '.join(map(repr, _FACTORIES))}; "
                         f"found {name!r}")
    return _FACTORIES[name](configuration, campaign)


def register_estimator(name, factory):
    """Register an estimator factory under a name.

    ``factory(configuration, campaign) -> estimator or None`` becomes known as ``name``.

    The estimator must implement the batch interface of
    :func:`sftc.simulate.simulate_closed_loop`. Registration is per process: with a
    process or Dask executor the factory must be registered in the workers too (e.g.
    at import of the module that defines it).

    Examples
    --------
    An estimator that reuses the configuration's observer under another name:

    >>> from sftc.campaign import Campaign, run_campaign
    >>> register_estimator("my-uio", lambda cfg, campaign: cfg.observer)
    >>> c = Campaign(configs=("paper",), estimators=("my-uio",), faults=("bias",),
    ...              seeds=1, t_final=0.3, measurement_noise=0.0)
    >>> [r["status"] for r in run_campaign(c, progress=False)]
    ['ok']
    """
    if not isinstance(name, str) or not name:
        raise TypeError(f"name must be a non-empty str; found {name!r}")
    if not callable(factory):
        raise TypeError(f"factory must be callable; found {type(factory).__name__}")
    _FACTORIES[name] = factory

