"""Sensor fault library: parameterised, seeded fault generators.

Every generator takes the sample grid ``timepts`` (1-D, increasing, seconds) and returns a
:class:`FaultSignal` that carries the fault's values on that grid, its ground-truth
active intervals (for detection metrics) and the parameters that made it.

=================  ===========  ====================================================
kind               mode         faulty measurement on the active interval
=================  ===========  ====================================================
``paper``          additive     ``y + s`` with ``s`` the paper's profile (58)
``bias``           additive     ``y + magnitude``
``ramp``           additive     ``y + slope (t - t_on)`` (drift)
``intermittent``   additive     ``y + magnitude`` during pulses
``noise_burst``    additive     ``y + N(0, std^2)`` samples
``gain``           gain         ``y * factor``, i.e. ``y (1 + g)``, ``g = factor - 1``
``stuck_at``       stuck        ``y`` held at its value at onset (or at ``value``)
=================  ===========  ====================================================

Conventions
-----------
- Active intervals are half-open, ``[t_on, t_off)``: a fault is active at its onset
  sample and healthy again at ``t_off``. ``t_off=None`` means "until the end of the
  record" and is stored as ``math.inf``.
- Breakpoints are compared with a tolerance of ``1e-9`` s, so a grid ``k * dt`` that lands
  on a breakpoint only up to rounding still switches at that sample.
- Every random generator takes ``seed``: an ``int``, a ``numpy.random.Generator`` (used
  as is, so a caller can draw several signals from one stream) or ``None``
  (fresh OS entropy, not reproducible); see :func:`as_generator`.

The paper (section 4.3) studies one additive fault only, (58); the other kinds are the
usual sensor-fault classes of the FDI literature, added for fault campaigns.

The package: ``_signal`` (:class:`FaultSignal`), ``_paper`` (the paper's profile (58)),
and here the generators of the other kinds and the registry.
"""

import inspect
import math

import numpy as np

from .._validate import TIME_TOL, as_generator, as_timepts, real
from ._paper import (GAP_POLICIES, PAPER_FAULT_BREAKPOINTS, check_gap, paper_fault,
                     paper_fault_intervals, paper_profile)
from ._signal import FaultSignal, _active, _onset_window

__all__ = [
    "as_generator",
    "FaultSignal",
    "paper_profile",
    "bias",
    "ramp",
    "intermittent",
    "stuck_at",
    "gain",
    "noise_burst",
    "FAULTS",
    "make_fault",
    "default_params",
]


def bias(timepts, t_on, magnitude, t_off=None):
    """Return a constant additive bias on ``[t_on, t_off)``.

    Parameters
    ----------
    timepts : array_like, shape (T,)
        Sample times (s).
    t_on : float
        Onset time (s); the bias is present at the first sample ``>= t_on``.
    magnitude : float
        Bias added to the measurement (nonzero).
    t_off : float, optional
        End time (s), first healthy instant; ``None`` for "until the end".

    Returns
    -------
    FaultSignal
        Additive, one interval ``(t_on, t_off)``.

    Examples
    --------
    >>> import numpy as np
    >>> bias(np.arange(5.0), t_on=1.0, magnitude=-0.5, t_off=3.0).values.tolist()
    [0.0, -0.5, -0.5, 0.0, 0.0]
    """
    t = as_timepts(timepts)
    t_on, t_off = _onset_window(t, t_on, t_off)
    magnitude = real("magnitude", magnitude)
    if magnitude == 0:
        raise ValueError("magnitude must be nonzero (a zero bias is no fault); found 0.0")
    values = np.where(_active(t, t_on, t_off), magnitude, 0.0)
    return FaultSignal(
        values,
        [(t_on, t_off)],
        "bias",
        {"t_on": t_on, "magnitude": magnitude, "t_off": t_off},
    )


def ramp(timepts, t_on, slope, t_off=None):
    """Return a drift ``slope (t - t_on)`` on ``[t_on, t_off)``.

    Parameters
    ----------
    timepts : array_like, shape (T,)
        Sample times (s).
    t_on : float
        Onset time (s); the drift starts from zero there.
    slope : float
        Drift rate (measurement units per second, nonzero).
    t_off : float, optional
        End time (s): the sensor is healthy again from ``t_off`` (the drift does not
        persist); ``None`` for "until the end".

    Returns
    -------
    FaultSignal
        Additive, one interval ``(t_on, t_off)``.

    Notes
    -----
    The value is exactly zero at the onset sample, so ``values != 0`` and
    :meth:`FaultSignal.active_mask` (which follows ``intervals``) differ at the onset
    sample; detection metrics should use ``intervals``.

    Examples
    --------
    >>> import numpy as np
    >>> ramp(np.arange(5.0), t_on=1.0, slope=0.5, t_off=4.0).values.tolist()
    [0.0, 0.0, 0.5, 1.0, 0.0]
    """
    t = as_timepts(timepts)
    t_on, t_off = _onset_window(t, t_on, t_off)
    slope = real("slope", slope)
    if slope == 0:
        raise ValueError("slope must be nonzero (a zero drift is no fault); found 0.0")
    values = np.where(_active(t, t_on, t_off), slope * (t - t_on), 0.0)
    return FaultSignal(
        values, [(t_on, t_off)], "ramp", {"t_on": t_on, "slope": slope, "t_off": t_off}
    )


def intermittent(timepts, t_on, t_off, magnitude, period, duty, seed=None):
    """Return intermittent pulses on ``[t_on, t_off)``.

    Parameters
    ----------
    timepts : array_like, shape (T,)
        Sample times (s).
    t_on, t_off : float
        The pulse train occupies ``[t_on, t_off)`` (s); the last pulse is cut at
        ``t_off``.
    magnitude : float
        Pulse height, added to the measurement (nonzero).
    period : float
        Pulse period (s), > 0.
    duty : float
        Fraction of each period the pulse is on, in (0, 1]. The pulse width
        ``duty * period`` must be at least one sample step.
    seed : int, numpy.random.Generator or None
        ``None``: regular pulses starting at ``t_on + k period``. Otherwise each pulse
        starts at a random offset drawn uniformly in ``[0, (1 - duty) period)`` after
        ``t_on + k period`` (jitter), so pulses stay in their own period slot and never
        overlap.

    Returns
    -------
    FaultSignal
        Additive, one interval per pulse.

    Examples
    --------
    >>> import numpy as np
    >>> f = intermittent(np.arange(10.0), 2.0, 8.0, magnitude=1.0, period=3.0,
    ...                  duty=1 / 3)
    >>> f.values.tolist()
    [0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0]
    >>> f.intervals
    [(2.0, 3.0), (5.0, 6.0)]
    """
    t = as_timepts(timepts)
    t_off = real("t_off", t_off)  # required for a pulse train
    t_on, t_off = _onset_window(t, t_on, t_off)
    magnitude = real("magnitude", magnitude)
    if magnitude == 0:
        raise ValueError("magnitude must be nonzero; found 0.0")
    period = real("period", period, positive=True)
    duty = real("duty", duty, positive=True)
    if duty > 1:
        raise ValueError(f"duty must be in (0, 1]; found {duty}")
    width = duty * period
    step = float(np.min(np.diff(t))) if t.size > 1 else 0.0
    if width < step - TIME_TOL:
        raise ValueError(
            f"the pulse width duty*period = {width} must be at least the sample step "
            f"{step}; increase period or duty"
        )
    rng = None if seed is None else as_generator(seed)
    n_slots = int(math.ceil((t_off - t_on) / period - 1e-12))
    values = np.zeros_like(t)
    intervals = []
    for k in range(n_slots):
        start = t_on + k * period
        if rng is not None:
            start += rng.uniform(0.0, (1.0 - duty) * period) if duty < 1 else 0.0
        stop = min(start + width, t_off)
        if start >= t_off - TIME_TOL or start > t[-1] + TIME_TOL:
            continue
        mask = _active(t, start, stop)
        if not np.any(mask):  # jittered pulse between two samples: no ground truth
            continue
        values[mask] = magnitude
        intervals.append((start, stop))
    params = {
        "t_on": t_on,
        "t_off": t_off,
        "magnitude": magnitude,
        "period": period,
        "duty": duty,
        "seed": seed,
    }
    return FaultSignal(values, intervals, "intermittent", params)


def stuck_at(timepts, t_on, t_off=None, value=None):
    """Return a stuck-at fault: the sensor freezes on an interval.

    Parameters
    ----------
    timepts : array_like, shape (T,)
        Sample times (s).
    t_on : float
        Onset time (s).
    t_off : float, optional
        End time (s); ``None`` for "until the end".
    value : float, optional
        Constant reading while stuck; ``None`` (default) holds the true output at its
        value at the onset sample.

    Returns
    -------
    FaultSignal
        Mode ``"stuck"``: ``values`` is the 0/1 activity indicator; the faulty
        measurement is :meth:`FaultSignal.apply` and the additive-equivalent fault
        :meth:`FaultSignal.equivalent_additive`.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(5.0)
    >>> f = stuck_at(t, t_on=2.0)
    >>> f.values.tolist(), f.apply(10 * t).tolist()
    ([0.0, 0.0, 1.0, 1.0, 1.0], [0.0, 10.0, 20.0, 20.0, 20.0])
    >>> f.equivalent_additive(10 * t).tolist()
    [0.0, 0.0, 0.0, -10.0, -20.0]
    """
    t = as_timepts(timepts)
    t_on, t_off = _onset_window(t, t_on, t_off)
    value = real("value", value, allow_none=True)
    values = _active(t, t_on, t_off).astype(float)
    return FaultSignal(
        values,
        [(t_on, t_off)],
        "stuck_at",
        {"t_on": t_on, "t_off": t_off, "value": value},
        mode="stuck",
    )


def gain(timepts, t_on, factor, t_off=None):
    """Return a gain (scale) fault: the sensor reads ``factor * y``.

    Parameters
    ----------
    timepts : array_like, shape (T,)
        Sample times (s).
    t_on : float
        Onset time (s).
    factor : float
        Multiplier of the true output while faulty (``1`` would be healthy, so it is
        refused; ``0`` is a dead sensor reading zero).
    t_off : float, optional
        End time (s); ``None`` for "until the end".

    Returns
    -------
    FaultSignal
        Mode ``"gain"``: ``values`` is ``g = factor - 1`` on the interval and 0
        elsewhere, and the faulty measurement is ``y (1 + g)``.

    Examples
    --------
    >>> import numpy as np
    >>> f = gain(np.arange(4.0), t_on=1.0, factor=1.5, t_off=3.0)
    >>> f.values.tolist(), f.apply([2.0, 2.0, 2.0, 2.0]).tolist()
    ([0.0, 0.5, 0.5, 0.0], [2.0, 3.0, 3.0, 2.0])
    """
    t = as_timepts(timepts)
    t_on, t_off = _onset_window(t, t_on, t_off)
    factor = real("factor", factor)
    if factor == 1:
        raise ValueError("factor must differ from 1 (factor 1 is a healthy sensor)")
    values = np.where(_active(t, t_on, t_off), factor - 1.0, 0.0)
    return FaultSignal(
        values,
        [(t_on, t_off)],
        "gain",
        {"t_on": t_on, "factor": factor, "t_off": t_off},
        mode="gain",
    )


def noise_burst(timepts, t_on, t_off, std, seed):
    """Return a burst of white Gaussian noise on ``[t_on, t_off)``.

    Parameters
    ----------
    timepts : array_like, shape (T,)
        Sample times (s).
    t_on, t_off : float
        Burst interval (s).
    std : float
        Standard deviation of the added noise, > 0.
    seed : int, numpy.random.Generator or None
        Random source; see :func:`as_generator`. Only the samples inside the burst are
        drawn, in time order.

    Returns
    -------
    FaultSignal
        Additive, one interval ``(t_on, t_off)``.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(6.0)
    >>> f = noise_burst(t, 2.0, 4.0, std=0.3, seed=0)
    >>> bool(np.all(f.values[[0, 1, 4, 5]] == 0)), f.intervals
    (True, [(2.0, 4.0)])
    >>> bool(np.array_equal(f.values, noise_burst(t, 2.0, 4.0, 0.3, seed=0).values))
    True
    """
    t = as_timepts(timepts)
    t_off = real("t_off", t_off)
    t_on, t_off = _onset_window(t, t_on, t_off)
    std = real("std", std, positive=True)
    rng = as_generator(seed)
    mask = _active(t, t_on, t_off)
    values = np.zeros_like(t)
    values[mask] = rng.normal(0.0, std, size=int(mask.sum()))
    return FaultSignal(
        values,
        [(t_on, t_off)],
        "noise_burst",
        {"t_on": t_on, "t_off": t_off, "std": std, "seed": seed},
    )


# --------------------------------------------------------------------------- registry
#: kind -> generator; every generator's first argument is ``timepts``
FAULTS = {
    "paper": paper_profile,
    "bias": bias,
    "ramp": ramp,
    "intermittent": intermittent,
    "stuck_at": stuck_at,
    "gain": gain,
    "noise_burst": noise_burst,
}

_RANDOM_KINDS = ("intermittent", "noise_burst")


def default_params(kind, t):
    """Default parameters of the fault ``kind`` on the grid ``t`` (see :func:`make_fault`)."""
    span = t[-1] - t[0]
    # the paper's fault lives on [2.945, 10) s of a 15 s record: start at 20 % of the
    # record and end at 2/3 of it (3 s and 10 s on the paper's grid)
    t_on = float(t[0] + 0.2 * span)
    t_off = float(t[0] + 2.0 * span / 3.0)
    return {
        "paper": {"gap": "zero"},
        "bias": {"t_on": t_on, "magnitude": 0.75, "t_off": t_off},
        "ramp": {"t_on": t_on, "slope": 1.0 / max(t_off - t_on, 1e-12), "t_off": t_off},
        "intermittent": {
            "t_on": t_on,
            "t_off": t_off,
            "magnitude": 0.75,
            "period": span / 15.0 if span > 0 else 1.0,
            "duty": 0.5,
        },
        "stuck_at": {"t_on": t_on, "t_off": t_off},
        "gain": {"t_on": t_on, "factor": 0.5, "t_off": t_off},
        "noise_burst": {"t_on": t_on, "t_off": t_off, "std": 0.5},
    }[kind]


def make_fault(kind, timepts, seed=None, **params):
    """Build a fault of registry ``kind`` with sensible defaults.

    Parameters
    ----------
    kind : str
        A key of :data:`FAULTS`.
    timepts : array_like, shape (T,)
        Sample times (s).
    seed : int, numpy.random.Generator or None
        Passed to the random kinds (``intermittent``: jitter; ``noise_burst``); ignored
        by the deterministic ones, so a campaign can pass it uniformly.
    **params
        Parameters of the generator, overriding the defaults.

    Returns
    -------
    FaultSignal

    Raises
    ------
    ValueError
        If ``kind`` is unknown (the message lists the known kinds).
    TypeError
        If a parameter is not one of the generator's (the message names it).

    Notes
    -----
    Defaults (``span = timepts[-1] - timepts[0]``, so 3 s and 10 s on the paper's
    15 s grid): active on ``[t0 + 0.2 span, t0 + 2/3 span)`` like the paper's fault
    ([2.945, 10) s), with sizes comparable to it (its plateau is 0.75): bias 0.75;
    ramp reaching 1.0 at ``t_off``; intermittent 0.75, period ``span / 15``, duty 0.5;
    gain factor 0.5 (about -0.75 on the paper's reference of mean 1.5); noise burst
    std 0.5; stuck-at holding the value at onset; the paper's profile with
    ``gap="zero"``.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0.0, 15.0, 16)
    >>> f = make_fault("bias", t)
    >>> f.intervals, float(f.values.max())
    ([(3.0, 10.0)], 0.75)
    >>> make_fault("bias", t, magnitude=0.2).params["magnitude"]
    0.2
    """
    if not isinstance(kind, str):
        raise TypeError(f"kind must be a str; found {type(kind).__name__}")
    if kind not in FAULTS:
        raise ValueError(
            f"kind must be one of {', '.join(map(repr, FAULTS))}; found {kind!r}"
        )
    t = as_timepts(timepts)
    func = FAULTS[kind]
    allowed = [p for p in inspect.signature(func).parameters if p not in ("timepts", "seed")]
    unknown = sorted(set(params) - set(allowed))
    if unknown:
        raise TypeError(
            f"make_fault({kind!r}) got unexpected parameter(s): {', '.join(unknown)}; "
            f"allowed: {', '.join(allowed)}"
        )
    kwargs = {**default_params(kind, t), **params}
    if kind in _RANDOM_KINDS:
        kwargs["seed"] = seed
    elif seed is not None:
        as_generator(seed)  # unused by this kind, but a bad seed is still refused
    return func(t, **kwargs)
