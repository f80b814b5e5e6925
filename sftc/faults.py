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
"""

import inspect
import math
import numbers
from dataclasses import dataclass, field

import numpy as np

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
]

#: tolerance (s) used when a time is compared with a breakpoint or a window bound
_TIME_TOL = 1e-9

_MODES = ("additive", "gain", "stuck")


# --------------------------------------------------------------------------- helpers
def as_generator(seed):
    """Return a ``numpy.random.Generator`` for ``seed``.

    Parameters
    ----------
    seed : int, numpy.random.Generator, numpy.random.SeedSequence or None
        An ``int`` (>= 0) or a ``SeedSequence`` seeds a new PCG64 generator; a
        ``Generator`` is returned unchanged (its stream is shared with the caller);
        ``None`` gives a generator seeded from OS entropy (not reproducible).

    Returns
    -------
    numpy.random.Generator

    Raises
    ------
    TypeError
        If ``seed`` is of another type (``bool`` and ``float`` included).
    ValueError
        If ``seed`` is a negative integer.

    Examples
    --------
    >>> a = as_generator(7).random()
    >>> b = as_generator(7).random()
    >>> a == b
    True
    >>> rng = as_generator(1)
    >>> as_generator(rng) is rng
    True
    """
    if isinstance(seed, np.random.Generator):
        return seed
    if seed is None or isinstance(seed, np.random.SeedSequence):
        return np.random.default_rng(seed)
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral):
        raise TypeError(
            "seed must be an int >= 0, a numpy.random.Generator, a SeedSequence or None; "
            f"found {type(seed).__name__}"
        )
    if seed < 0:
        raise ValueError(f"seed must be a non-negative int; found {seed}")
    return np.random.default_rng(int(seed))


def _real(name, value, *, positive=False, nonneg=False, allow_none=False):
    """Return ``value`` as a finite float, checking its sign (internal)."""
    if value is None:
        if allow_none:
            return None
        raise TypeError(f"{name} must be a real number; found None")
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a real number; found {type(value).__name__}")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite; found {value}")
    if positive and value <= 0:
        raise ValueError(f"{name} must be positive; found {value}")
    if nonneg and value < 0:
        raise ValueError(f"{name} must be non-negative; found {value}")
    return value


def _as_timepts(timepts, name="timepts"):
    """Return ``timepts`` as a finite, strictly increasing 1-D float array (internal)."""
    try:
        t = np.asarray(timepts, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(
            f"{name} must be a 1-D array of times; found {type(timepts).__name__}"
        ) from None
    if t.ndim != 1 or t.size == 0:
        raise ValueError(
            f"{name} must be a non-empty 1-D array; found an array of shape {t.shape}"
        )
    if not np.all(np.isfinite(t)):
        idx = int(np.flatnonzero(~np.isfinite(t))[0])
        raise ValueError(f"{name} must be finite; found {t[idx]} at index {idx}")
    if t.size > 1 and np.any(np.diff(t) <= 0):
        idx = int(np.flatnonzero(np.diff(t) <= 0)[0])
        raise ValueError(
            f"{name} must be strictly increasing; found {name}[{idx}]={t[idx]} "
            f">= {name}[{idx + 1}]={t[idx + 1]}"
        )
    return t


def _as_traj(name, value, n_time=None):
    """Return a finite float array of shape (T,) or (N, T) (time last; internal)."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(
            f"{name} must be an array of numbers; found {type(value).__name__}"
        ) from None
    if arr.ndim not in (1, 2) or arr.shape[-1] == 0:
        raise ValueError(
            f"{name} must have shape (T,) or (N, T) with T > 0; found shape {arr.shape}"
        )
    if n_time is not None and arr.shape[-1] != n_time:
        raise ValueError(
            f"{name} must have {n_time} samples along its last (time) axis; "
            f"found shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        bad = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
        raise ValueError(f"{name} must be finite; found {arr[bad]} at index {bad}")
    return arr


def _active(timepts, t_on, t_off):
    """Mask of samples in ``[t_on, t_off)`` with the breakpoint tolerance (internal)."""
    mask = timepts >= t_on - _TIME_TOL
    if t_off is not None and math.isfinite(t_off):
        mask &= timepts < t_off - _TIME_TOL
    return mask


def _onset_window(timepts, t_on, t_off):
    """Check ``t_on`` / ``t_off`` against the grid; return ``(t_on, t_off)`` (internal)."""
    t_on = _real("t_on", t_on)
    t_off = _real("t_off", t_off, allow_none=True)
    if t_off is None:
        t_off = math.inf
    if t_off <= t_on:
        raise ValueError(f"t_off must be greater than t_on={t_on}; found t_off={t_off}")
    if t_on > timepts[-1] + _TIME_TOL:
        raise ValueError(
            f"t_on must not be after the last sample {timepts[-1]} (the fault would "
            f"never be active); found t_on={t_on}"
        )
    if not np.any(_active(timepts, t_on, t_off)):
        raise ValueError(
            f"the interval [t_on, t_off) = [{t_on}, {t_off}) contains no sample of timepts"
        )
    return t_on, t_off


# --------------------------------------------------------------------------- result
@dataclass(frozen=True, eq=False)
class FaultSignal:
    """A sensor fault on a sample grid, with its ground truth.

    Parameters
    ----------
    values : array_like, shape (T,)
        The fault on the grid. Its meaning depends on ``mode``: the additive fault
        ``s_k`` (``"additive"``), the relative gain error ``g_k`` with
        ``y_faulty = y (1 + g_k)`` (``"gain"``), or the 0/1 activity indicator
        (``"stuck"``). Stored as a read-only float array.
    intervals : list of (float, float)
        Ground-truth active intervals ``[t_on, t_off)``; ``t_off`` may be ``math.inf``.
    kind : str
        Registry name of the generator (a key of :data:`FAULTS`), or a user label.
    params : dict
        The generator's parameters (``timepts`` excluded).
    mode : {"additive", "gain", "stuck"}
        How ``values`` acts on the measurement; see :meth:`apply`.

    Notes
    -----
    For every mode, :meth:`apply` gives the faulty measurement and
    :meth:`equivalent_additive` the additive fault ``y_faulty - y_true`` that the
    observer of the paper estimates as ``s_hat`` (``F_s s_k`` in (17), (37)). For additive
    faults that is ``values`` itself; for gain and stuck-at faults it depends on the
    true output, so it is known only once ``y_true`` is.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(5.0)
    >>> f = bias(t, t_on=2.0, magnitude=0.5)
    >>> f.values.tolist(), f.intervals, f.mode
    ([0.0, 0.0, 0.5, 0.5, 0.5], [(2.0, inf)], 'additive')
    >>> f.apply(np.ones(5), t).tolist()
    [1.0, 1.0, 1.5, 1.5, 1.5]
    """

    values: np.ndarray
    intervals: list
    kind: str
    params: dict = field(default_factory=dict)
    mode: str = "additive"

    def __post_init__(self):
        values = _as_traj("values", self.values)
        if values.ndim != 1:
            raise ValueError(f"values must be 1-D (T,); found shape {values.shape}")
        values = values.copy()
        values.flags.writeable = False
        object.__setattr__(self, "values", values)
        if self.mode not in _MODES:
            raise ValueError(
                f"mode must be one of {', '.join(map(repr, _MODES))}; found {self.mode!r}"
            )
        if not isinstance(self.kind, str):
            raise TypeError(f"kind must be a str; found {type(self.kind).__name__}")
        if self.mode == "stuck" and not np.all((values == 0) | (values == 1)):
            raise ValueError("values must be the 0/1 activity indicator for mode='stuck'; "
                             f"found {values[(values != 0) & (values != 1)][0]}")
        if not isinstance(self.params, dict):
            raise TypeError(f"params must be a dict; found {type(self.params).__name__}")
        if isinstance(self.intervals, (str, bytes)) or not hasattr(self.intervals,
                                                                   "__iter__"):
            raise TypeError("intervals must be a list of (t_on, t_off) pairs; found "
                            f"{type(self.intervals).__name__}")
        intervals = []
        for item in self.intervals:
            try:
                t_on, t_off = (float(v) for v in item)
            except (TypeError, ValueError):
                raise TypeError(
                    f"intervals must be a list of (t_on, t_off) pairs; found {item!r}"
                ) from None
            if not t_off > t_on:
                raise ValueError(
                    f"each interval needs t_off > t_on; found ({t_on}, {t_off})"
                )
            intervals.append((t_on, t_off))
        object.__setattr__(self, "intervals", intervals)
        object.__setattr__(self, "params", dict(self.params))

    def active_mask(self, timepts):
        """Return the ground-truth activity mask on ``timepts``.

        Parameters
        ----------
        timepts : array_like, shape (T,)
            Sample times (s).

        Returns
        -------
        numpy.ndarray of bool, shape (T,)
            True at samples inside some ``[t_on, t_off)`` (breakpoint tolerance 1e-9 s).

        Examples
        --------
        >>> import numpy as np
        >>> t = np.arange(4.0)
        >>> ramp(t, t_on=1.0, slope=1.0).active_mask(t).tolist()
        [False, True, True, True]
        """
        t = _as_timepts(timepts)
        mask = np.zeros(t.shape, dtype=bool)
        for t_on, t_off in self.intervals:
            mask |= _active(t, t_on, t_off)
        return mask

    def _check(self, y_true, timepts):
        y = _as_traj("y_true", y_true, self.values.shape[0])
        if timepts is not None:
            t = _as_timepts(timepts)
            if t.shape[0] != self.values.shape[0]:
                raise ValueError(
                    f"timepts must have {self.values.shape[0]} samples (as values); "
                    f"found {t.shape[0]}"
                )
        return y

    def apply(self, y_true, timepts=None):
        """Return the faulty measurement for the true output ``y_true``.

        Parameters
        ----------
        y_true : array_like, shape (T,) or (N, T)
            Fault-free measurement, time last (a batch of N runs is allowed).
        timepts : array_like, shape (T,), optional
            The grid the fault was generated on; only checked for length.

        Returns
        -------
        numpy.ndarray
            Same shape as ``y_true``: ``y + values`` (additive), ``y (1 + values)``
            (gain), or ``y`` held during each active block at its value at the block's
            first sample, or at ``params["value"]`` when that is set (stuck).

        Examples
        --------
        >>> import numpy as np
        >>> t = np.arange(5.0)
        >>> stuck_at(t, t_on=1.0, t_off=3.0).apply(t, t).tolist()
        [0.0, 1.0, 1.0, 3.0, 4.0]
        """
        y = self._check(y_true, timepts)
        if self.mode == "additive":
            return y + self.values
        if self.mode == "gain":
            return y * (1.0 + self.values)
        active = self.values != 0
        value = self.params.get("value")
        if value is not None:
            return np.where(active, float(value), y)
        idx = np.arange(active.shape[0])
        start = active & ~np.concatenate(([False], active[:-1]))
        hold = np.maximum.accumulate(np.where(start, idx, 0))
        return np.where(active, y[..., hold], y)

    def equivalent_additive(self, y_true, timepts=None):
        """Return the additive-equivalent fault ``apply(y_true) - y_true``.

        Examples
        --------
        >>> import numpy as np
        >>> t = np.arange(4.0)
        >>> gain(t, t_on=2.0, factor=0.5).equivalent_additive(2 * np.ones(4)).tolist()
        [0.0, 0.0, -1.0, -1.0]
        """
        y = self._check(y_true, timepts)
        return self.apply(y) - y


# ------------------------------------------------------------------ the paper's fault (58)
# Evaluated here; documented and re-exported by sftc.scenario, which builds on this
# module (one import direction: scenario -> faults).
# policies for the gap [7.75, 8.75) s where (58) is undefined
GAP_POLICIES = ("zero", "hold", "interp")

# breakpoints of (58) in seconds; the piece starting at each applies from it on
PAPER_FAULT_BREAKPOINTS = (2.945, 3.9275, 7.0, 7.25, 7.75, 8.75, 10.0)

_GAP_START_VALUE = -2.55 * 7.75 + 17.7  # -2.0625, the 5th piece of (58) at 7.75 s
_GAP_END_VALUE = 0.8125 * 8.75 - 6.034375  # 1.075, the 6th piece of (58) at 8.75 s


def _check_gap(gap):
    if gap not in GAP_POLICIES:
        raise ValueError(
            f"gap must be one of {', '.join(map(repr, GAP_POLICIES))}; found {gap!r}"
        )
    return gap


def _as_times(t, name="t"):
    """Return ``t`` as a finite float array (any shape) and whether it was scalar."""
    try:
        arr = np.asarray(t, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(
            f"{name} must be a real number or array; found {type(t).__name__}"
        ) from None
    if not np.all(np.isfinite(arr)):
        bad = arr[~np.isfinite(arr)].flat[0]
        raise ValueError(f"{name} must be finite; found {bad}")
    return arr, arr.ndim == 0



def paper_fault(t, gap="zero"):
    r"""Return the paper's sensor fault profile (58).

    Parameters
    ----------
    t : float or array_like
        Time(s) in seconds.
    gap : {"zero", "hold", "interp"}
        Value on [7.75, 8.75) s, where (58) is undefined: ``"zero"`` (default) 0,
        ``"hold"`` -2.0625 (the previous piece's value at 7.75 s), ``"interp"`` the line
        from -2.0625 at 7.75 s to 1.075 at 8.75 s.

    Returns
    -------
    float or numpy.ndarray
        ``s(t)``, same shape as ``t``.

    Raises
    ------
    ValueError
        If ``gap`` is not a known policy, or ``t`` is not finite.

    Notes
    -----
    With left-closed pieces (the new piece starts at its breakpoint):

    .. math::

        s(t) = \begin{cases}
        0 & t < 2.945 \\
        0.75 \sin(8 t) + 1 & 2.945 \le t < 3.9275 \\
        0.75 & 3.9275 \le t < 7 \\
        2.55 t - 17.1 & 7 \le t < 7.25 \\
        -2.55 t + 17.7 & 7.25 \le t < 7.75 \\
        \text{gap policy} & 7.75 \le t < 8.75 \\
        0.8125 t - 6.034375 & 8.75 \le t < 10 \\
        0 & t \ge 10
        \end{cases}

    The paper's (58) has closed intervals on both sides and no piece on (7.75, 8.75);
    this departs from it only where it is ambiguous or silent. See :mod:`sftc.scenario`
    for the list of jumps.

    References
    ----------
    The paper, eq (58).

    Examples
    --------
    >>> [round(paper_fault(t), 4) for t in (2.0, 5.0, 7.25, 8.0, 9.0, 10.0)]
    [0.0, 0.75, -0.7875, 0.0, 1.2781, 0.0]
    >>> round(paper_fault(8.0, gap="hold"), 4), round(paper_fault(8.0, gap="interp"), 4)
    (-2.0625, -1.2781)
    """
    _check_gap(gap)
    arr, scalar = _as_times(t)
    # piece index: number of breakpoints at or before t (left-closed pieces)
    piece = np.searchsorted(np.asarray(PAPER_FAULT_BREAKPOINTS) - _TIME_TOL, arr, side="right")
    if gap == "zero":
        gap_value = np.zeros_like(arr)
    elif gap == "hold":
        gap_value = np.full_like(arr, _GAP_START_VALUE)
    else:  # "interp"
        gap_value = _GAP_START_VALUE + (arr - 7.75) * (_GAP_END_VALUE - _GAP_START_VALUE)
    out = np.select(
        [piece == k for k in range(8)],
        [
            np.zeros_like(arr),  # t < 2.945
            0.75 * np.sin(8.0 * arr) + 1.0,  # [2.945, 3.9275)
            np.full_like(arr, 0.75),  # [3.9275, 7)
            2.55 * arr - 17.1,  # [7, 7.25)
            -2.55 * arr + 17.7,  # [7.25, 7.75)
            gap_value,  # [7.75, 8.75): undefined in (58)
            0.8125 * arr - 6.034375,  # [8.75, 10)
            np.zeros_like(arr),  # t >= 10
        ],
    )
    return float(out) if scalar else out


def paper_fault_intervals(gap="zero"):
    """Return the ground-truth active intervals of (58).

    Parameters
    ----------
    gap : {"zero", "hold", "interp"}
        Gap policy, as in :func:`paper_fault`.

    Returns
    -------
    list of (float, float)
        Half-open intervals ``[t_on, t_off)`` in seconds.

    Examples
    --------
    >>> paper_fault_intervals()
    [(2.945, 7.75), (8.75, 10.0)]
    >>> paper_fault_intervals("interp")
    [(2.945, 10.0)]
    """
    _check_gap(gap)
    if gap == "zero":
        return [(2.945, 7.75), (8.75, 10.0)]
    return [(2.945, 10.0)]


# --------------------------------------------------------------------------- generators
def paper_profile(timepts, gap="zero"):
    """Return the paper's sensor fault (58) as a :class:`FaultSignal`.

    Parameters
    ----------
    timepts : array_like, shape (T,)
        Sample times (s).
    gap : {"zero", "hold", "interp"}
        Policy on [7.75, 8.75) s where (58) is undefined; see
        :func:`sftc.scenario.paper_fault`.

    Returns
    -------
    FaultSignal
        Additive; ``intervals`` are ``[(2.945, 7.75), (8.75, 10.0)]`` for ``gap="zero"``
        and ``[(2.945, 10.0)]`` for ``"hold"`` and ``"interp"``.

    Examples
    --------
    >>> import numpy as np
    >>> f = paper_profile(np.array([2.0, 5.0, 8.0, 9.0, 11.0]))
    >>> f.values.round(4).tolist()
    [0.0, 0.75, 0.0, 1.2781, 0.0]
    >>> f.intervals
    [(2.945, 7.75), (8.75, 10.0)]
    """
    t = _as_timepts(timepts)
    values = paper_fault(t, gap=gap)
    return FaultSignal(
        values=values,
        intervals=paper_fault_intervals(gap),
        kind="paper",
        params={"gap": gap},
    )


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
    t = _as_timepts(timepts)
    t_on, t_off = _onset_window(t, t_on, t_off)
    magnitude = _real("magnitude", magnitude)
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
    t = _as_timepts(timepts)
    t_on, t_off = _onset_window(t, t_on, t_off)
    slope = _real("slope", slope)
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
    t = _as_timepts(timepts)
    t_off = _real("t_off", t_off)  # required for a pulse train
    t_on, t_off = _onset_window(t, t_on, t_off)
    magnitude = _real("magnitude", magnitude)
    if magnitude == 0:
        raise ValueError("magnitude must be nonzero; found 0.0")
    period = _real("period", period, positive=True)
    duty = _real("duty", duty, positive=True)
    if duty > 1:
        raise ValueError(f"duty must be in (0, 1]; found {duty}")
    width = duty * period
    step = float(np.min(np.diff(t))) if t.size > 1 else 0.0
    if width < step - _TIME_TOL:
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
        if start >= t_off - _TIME_TOL or start > t[-1] + _TIME_TOL:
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
    t = _as_timepts(timepts)
    t_on, t_off = _onset_window(t, t_on, t_off)
    value = _real("value", value, allow_none=True)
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
    t = _as_timepts(timepts)
    t_on, t_off = _onset_window(t, t_on, t_off)
    factor = _real("factor", factor)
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
    t = _as_timepts(timepts)
    t_off = _real("t_off", t_off)
    t_on, t_off = _onset_window(t, t_on, t_off)
    std = _real("std", std, positive=True)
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


def _defaults(kind, t):
    """Default parameters of ``kind`` on grid ``t`` (internal)."""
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
    t = _as_timepts(timepts)
    func = FAULTS[kind]
    allowed = [p for p in inspect.signature(func).parameters if p not in ("timepts", "seed")]
    unknown = sorted(set(params) - set(allowed))
    if unknown:
        raise TypeError(
            f"make_fault({kind!r}) got unexpected parameter(s): {', '.join(unknown)}; "
            f"allowed: {', '.join(allowed)}"
        )
    kwargs = {**_defaults(kind, t), **params}
    if kind in _RANDOM_KINDS:
        kwargs["seed"] = seed
    elif seed is not None:
        as_generator(seed)  # unused by this kind, but a bad seed is still refused
    return func(t, **kwargs)
