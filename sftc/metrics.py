"""Evaluation metrics: the paper's (59)-(61), tracking, fault and detection metrics.

Pure functions on arrays. A trajectory has shape (T,) or, for a batch of N runs,
(N, T) with time last; reductions over time return a ``float`` for (T,) input and an
array of shape (N,) for (N, T) input. A (T,) argument is broadcast against an (N, T) one
(e.g. one reference for N runs).

Windows ``[t0, t1]`` are closed on the sample grid: every sample with
``t0 - 1e-9 <= t <= t1 + 1e-9`` belongs to the window (the 1e-9 s tolerance absorbs
rounding of ``k * dt``), so adjacent windows such as [0.2, 5] and [5, 9] share the sample
at 5 s, as the paper's Table 2 rows do. Fault intervals, in contrast, are half-open
``[t_on, t_off)`` as in :mod:`sftc.faults`.

The paper's evaluation (section 4.3.2): the control error (59) ``e_ck = y_r - y_ck``, its
"maximum" (60) ``e_ckmax = y_r,max - y_ck,max`` (a difference of maxima, not the maximum
error; see :func:`e_ckmax_literal`) and the performance index (61)
``(1 - e_ckmax / e_smax) 100 %`` with ``e_smax = s_max - s_min``. The printed tables do
not follow (61); see :func:`performance`. For an honest comparison use
:func:`max_abs_error`, :func:`rms_error` and :func:`fault_rejection` beside them.
"""

import math

import numpy as np

from ._validate import TIME_TOL, as_intervals, as_timepts, as_traj, real

__all__ = [
    "PAPER_WINDOWS", "isolation_metrics", "clopper_pearson", "e_ck", "e_ckmax_literal",
    "e_smax", "performance", "implied_e_smax", "max_abs_error", "rms_error", "window_mask",
    "window_metrics", "fault_rejection", "tracking_rms", "tracking_max", "detection_delay",
    "false_alarm_rate", "false_alarm_counts", "missed_detection", "PAPER_TABLE2",
    "PAPER_TABLE3",
]

#: The evaluation windows of Tables 2 and 3 (s), over which (60) and (61) are taken.
PAPER_WINDOWS = [(0.2, 5.0), (5.0, 9.0), (0.2, 9.0), (9.0, 15.0)]

#: Table 2 of the paper (d_k = 0), rows in the order of ``PAPER_WINDOWS``; e_ckmax in the
#: signals' unit (printed as "mm"), performance in %
PAPER_TABLE2 = {
    "windows": list(PAPER_WINDOWS),
    "without_sftc": {
        "e_ckmax": (1.194, 0.6074, 1.194, 0.7511),
        "performance": (20.67, 34.9, 27.79, 24.89),
    },
    "with_sftc": {
        "e_ckmax": (0.0194, 0.0149, 0.0194, 0.7515),
        "performance": (98.06, 98.51, 98.26, 24.50),
    },
}

#: Table 3 of the paper, the columns with disturbance d_k (its d_k = 0 columns repeat
#: Table 2)
PAPER_TABLE3 = {
    "windows": list(PAPER_WINDOWS),
    "without_sftc": {
        "e_ckmax": (1.1181, 0.7154, 1.1181, 1.1188),
        "performance": (25.46, 28.46, 26.96, -11.88),
    },
    "with_sftc": {
        "e_ckmax": (0.3961, 0.3003, 0.3961, 0.8654),
        "performance": (73.60, 69.97, 71.76, 13.46),
    },
}


# --------------------------------------------------------------------------- helpers
def _out(x):
    """Return a 0-d result as float, otherwise as an array (internal)."""
    x = np.asarray(x)
    return float(x) if x.ndim == 0 else x


def _pair(name_a, a, name_b, b):
    """Validate two trajectories that must broadcast along time (internal)."""
    a = as_traj(name_a, a)
    b = as_traj(name_b, b, a.shape[-1])
    if a.ndim == 2 and b.ndim == 2 and a.shape[0] != b.shape[0]:
        raise ValueError(
            f"{name_a} and {name_b} must have the same number of runs; "
            f"found shapes {a.shape} and {b.shape}"
        )
    return a, b


def _window(t, t0, t1):
    """Validated window mask (internal)."""
    t0 = real("t0", t0)
    t1 = float(t[-1]) if t1 is None else real("t1", t1)
    if t1 < t0:
        raise ValueError(f"t1 must be >= t0={t0}; found t1={t1}")
    mask = (t >= t0 - TIME_TOL) & (t <= t1 + TIME_TOL)
    if not np.any(mask):
        raise ValueError(
            f"the window [{t0}, {t1}] contains no sample of timepts "
            f"(which spans [{t[0]}, {t[-1]}])"
        )
    return mask


def _alarm(alarm, n_time):
    """Validate an alarm record of 0/1 or bool, shape (T,) or (N, T) (internal)."""
    arr = np.asarray(alarm)
    if arr.ndim not in (1, 2) or arr.shape[-1] != n_time:
        raise ValueError(
            f"alarm must have shape (T,) or (N, T) with T = {n_time} (as timepts); "
            f"found shape {arr.shape}"
        )
    if arr.dtype != bool:
        if not np.issubdtype(arr.dtype, np.number) or not np.all((arr == 0) | (arr == 1)):
            raise ValueError("alarm must be boolean (or 0/1); found other values")
        arr = arr.astype(bool)
    return arr


def _in_interval(t, t_on, t_off):
    mask = t >= t_on - TIME_TOL
    if math.isfinite(t_off):
        mask &= t < t_off - TIME_TOL
    return mask


def _values(name_a, a, name_b, b):
    """Two arrays of numbers of broadcastable shapes, else an error naming them."""
    out = []
    for name, value in ((name_a, a), (name_b, b)):
        if value is None or isinstance(value, (str, bytes)):
            raise TypeError(f"{name} must be a number or an array of numbers; found "
                            f"{type(value).__name__}")
        try:
            out.append(np.asarray(value, dtype=float))
        except (TypeError, ValueError):
            raise TypeError(f"{name} must be a number or an array of numbers; found "
                            f"{type(value).__name__}") from None
    try:
        np.broadcast_shapes(out[0].shape, out[1].shape)
    except ValueError:
        raise ValueError(f"{name_a} and {name_b} must have broadcastable shapes; found "
                         f"{out[0].shape} and {out[1].shape}") from None
    return out


def _durations(t):
    """Time each sample stands for: until the next sample (internal)."""
    if t.size < 2:
        raise ValueError(f"timepts must have at least 2 samples; found {t.size}")
    d = np.diff(t)
    return np.append(d, d[-1])


# --------------------------------------------------------------------------- (59)-(61)
def e_ck(y_r, y_ck):
    """Return the position control error (59), ``y_r - y_ck``.

    Parameters
    ----------
    y_r : array_like, shape (T,) or (N, T)
        Reference (57).
    y_ck : array_like, shape (T,) or (N, T)
        The measured (compensated) position, ``y_ck`` of (56).

    Returns
    -------
    numpy.ndarray
        ``e_ck``, the broadcast shape.

    References
    ----------
    The paper, eq (59).

    Examples
    --------
    >>> e_ck([1.0, 2.0], [0.5, 2.5]).tolist()
    [0.5, -0.5]
    """
    y_r, y_ck = _pair("y_r", y_r, "y_ck", y_ck)
    return y_r - y_ck  # (59)


def e_ckmax_literal(y_r, y_ck):
    """Return (60) as printed: ``max(y_r) - max(y_ck)``.

    Parameters
    ----------
    y_r, y_ck : array_like, shape (T,) or (N, T)
        Reference and measured position on the evaluation window.

    Returns
    -------
    float or numpy.ndarray
        Shape () or (N,).

    Notes
    -----
    This is a difference of maxima, not the maximum of the error (59): it is zero for
    any response that reaches the reference's peak somewhere, whatever happens
    elsewhere, and it goes negative when the response overshoots the reference's
    maximum. The paper's Table 3 reports a negative performance (-11.88 %), consistent
    with such sign changes. :func:`max_abs_error` is the robust alternative.

    References
    ----------
    The paper, eq (60).

    Examples
    --------
    >>> round(e_ckmax_literal([1.0, 2.0, 1.0], [1.0, 1.8, 1.0]), 12)
    0.2
    >>> round(e_ckmax_literal([1.0, 2.0, 1.0], [2.3, 1.0, 1.0]), 6)  # overshoot
    -0.3
    """
    y_r, y_ck = _pair("y_r", y_r, "y_ck", y_ck)
    return _out(np.max(y_r, axis=-1) - np.max(y_ck, axis=-1))  # (60)


def e_smax(s):
    """Return the fault's range ``s_max - s_min`` used in (61).

    Parameters
    ----------
    s : array_like, shape (T,) or (N, T)
        Sensor fault on the evaluation window.

    Returns
    -------
    float or numpy.ndarray

    Examples
    --------
    >>> e_smax([0.0, 1.75, -0.5])
    2.25
    """
    s = as_traj("s", s)
    return _out(np.max(s, axis=-1) - np.min(s, axis=-1))


def performance(e_ckmax, e_smax):
    """Return the error performance (61) in percent.

    Parameters
    ----------
    e_ckmax : float or array_like
        The error measure of (60) (or any other, e.g. :func:`max_abs_error`).
    e_smax : float or array_like
        The fault's range ``s_max - s_min`` on the same window, > 0.

    Returns
    -------
    float or numpy.ndarray
        ``(1 - e_ckmax / e_smax) 100``.

    Raises
    ------
    ValueError
        If some ``e_smax`` is not positive (a fault-free window has no (61)).

    Notes
    -----
    The paper's printed percentages do not follow (61). Backing out
    ``e_smax = e_ckmax / (1 - p / 100)`` from each printed row (see
    :func:`implied_e_smax`; rows [0.2, 5], [5, 9], [0.2, 9], [9, 15] s) gives

    - Table 2, without SFTC: 1.505, 0.933, 1.654, 1.000;
      with SFTC: 1.000, 1.000, 1.115, 0.995;
    - Table 3 (with d_k), without SFTC: 1.500, 1.000, 1.531, 1.000;
      with SFTC: 1.500, 1.000, 1.403, 1.000,

    i.e. 0.93 to 1.51 inside Table 2 (1.65 with the [0.2, 9] row), whereas (58) gives
    ``e_smax`` = 1.75, 3.445, 3.810, 2.090 on those windows (1 ms grid,
    ``gap="zero"``; 3.447 and 3.8125 with ``"hold"``/``"interp"``): between 1.75 and
    3.81. The [0.2, 9] s percentages are the mean of the two rows above them, not (61)
    on that window: exactly for the columns without SFTC (27.785 printed 27.79;
    26.96), and 0.025 points below the mean for those with SFTC (98.285 printed 98.26;
    71.785 printed 71.76). The [0.2, 9] s ``e_ckmax`` is the larger of the two above.
    This function implements (61) as written.

    References
    ----------
    The paper, eq (61).

    Examples
    --------
    >>> round(performance(0.35, 1.75), 6)
    80.0
    """
    num, den = _values("e_ckmax", e_ckmax, "e_smax", e_smax)
    if not np.all(np.isfinite(num)):
        raise ValueError(f"e_ckmax must be finite; found {num}")
    if not np.all(np.isfinite(den)) or np.any(den <= 0):
        raise ValueError(
            f"e_smax must be positive and finite (the fault's range on the window); "
            f"found {den}"
        )
    return _out((1.0 - num / den) * 100.0)  # (61)


def implied_e_smax(e_ckmax, perf):
    """Return the ``e_smax`` for which (61) gives ``perf``.

    Parameters
    ----------
    e_ckmax : float or array_like
        A printed ``e_ckmax``.
    perf : float or array_like
        The printed performance (%), not 100.

    Returns
    -------
    float or numpy.ndarray
        ``e_ckmax / (1 - perf / 100)``.

    Examples
    --------
    >>> t2 = PAPER_TABLE2["without_sftc"]
    >>> implied_e_smax(t2["e_ckmax"], t2["performance"]).round(3).tolist()
    [1.505, 0.933, 1.654, 1.0]
    """
    num, p = _values("e_ckmax", e_ckmax, "perf", perf)
    for name, arr in (("e_ckmax", num), ("perf", p)):
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} must be finite; found {arr}")
    if np.any(p == 100):
        raise ValueError("perf must differ from 100 (e_smax would be infinite)")
    return _out(num / (1.0 - p / 100.0))


# --------------------------------------------------------------------------- errors
def max_abs_error(a, b):
    """Return ``max |a - b|`` over time.

    Parameters
    ----------
    a, b : array_like, shape (T,) or (N, T)

    Returns
    -------
    float or numpy.ndarray

    Examples
    --------
    >>> max_abs_error([1.0, 2.0, 3.0], [1.0, 2.5, 2.0])
    1.0
    """
    a, b = _pair("a", a, "b", b)
    return _out(np.max(np.abs(a - b), axis=-1))


def rms_error(a, b):
    """Return the root-mean-square of ``a - b`` over time.

    Parameters
    ----------
    a, b : array_like, shape (T,) or (N, T)

    Returns
    -------
    float or numpy.ndarray

    Examples
    --------
    >>> round(rms_error([0.0, 0.0], [3.0, -4.0]) ** 2, 12)
    12.5
    """
    a, b = _pair("a", a, "b", b)
    return _out(np.sqrt(np.mean((a - b) ** 2, axis=-1)))


def window_mask(timepts, t0, t1=None):
    """Return the mask of samples in the closed window ``[t0, t1]``.

    Parameters
    ----------
    timepts : array_like, shape (T,)
        Sample times (s), increasing.
    t0 : float
        Window start (s), included.
    t1 : float, optional
        Window end (s), included; ``None`` for the last sample.

    Returns
    -------
    numpy.ndarray of bool, shape (T,)

    Raises
    ------
    ValueError
        If ``t1 < t0`` or the window holds no sample.

    Examples
    --------
    >>> import numpy as np
    >>> window_mask(np.arange(6) * 0.1, 0.2, 0.4).tolist()
    [False, False, True, True, True, False]
    """
    return _window(as_timepts(timepts), t0, t1)


def window_metrics(timepts, y_r, x_true, y_ck, s, s_hat=None, windows=None):
    """Return the paper's and robust metrics on each evaluation window.

    Parameters
    ----------
    timepts : array_like, shape (T,)
        Sample times (s).
    y_r : array_like, shape (T,) or (N, T)
        Reference (57).
    x_true : array_like, shape (T,) or (N, T)
        True position (the plant's first state).
    y_ck : array_like, shape (T,) or (N, T)
        The signal evaluated by (59)-(60): the measurement fed to the PID, ``y_ck`` of
        (56) with SFTC, the faulty ``y`` without.
    s : array_like, shape (T,) or (N, T)
        The sensor fault actually applied.
    s_hat : array_like, shape (T,) or (N, T), optional
        Its estimate; ``None`` (no observer) gives ``nan`` fault errors.
    windows : list of (float, float), optional
        Closed windows ``[t0, t1]`` (s); default the paper's ``PAPER_WINDOWS``.

    Returns
    -------
    list of dict
        One dict per window with keys ``"t0"``, ``"t1"``, ``"e_ckmax"`` ((60),
        literal), ``"performance"`` ((61) with ``e_smax`` of ``s`` on the window;
        ``nan`` where ``s`` is constant there, e.g. fault-free runs),
        ``"max_abs_error"`` and ``"rms_error"`` (of ``y_r - x_true``, the true tracking
        error), ``"fault_max_error"`` and ``"fault_rmse"`` (of ``s - s_hat``). Values
        are floats, or arrays of shape (N,) for batches.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(11) * 0.1
    >>> y_r = np.ones(11); s = np.where(t >= 0.5, 0.5, 0.0)
    >>> m = window_metrics(t, y_r, 0.9 * y_r, 0.9 * y_r, s, windows=[(0.0, 1.0)])[0]
    >>> round(m["e_ckmax"], 6), round(m["performance"], 6), round(m["rms_error"], 6)
    (0.1, 80.0, 0.1)
    """
    t = as_timepts(timepts)
    n = t.shape[0]
    y_r = as_traj("y_r", y_r, n)
    x_true = as_traj("x_true", x_true, n)
    y_ck = as_traj("y_ck", y_ck, n)
    s = as_traj("s", s, n)
    if s_hat is not None:
        s_hat = as_traj("s_hat", s_hat, n)
    runs = {a.shape[0] for a in (y_r, x_true, y_ck, s, s_hat) if a is not None and a.ndim == 2}
    if len(runs) > 1:
        raise ValueError(
            f"all (N, T) arguments must have the same N; found N in {sorted(runs)}"
        )
    windows = PAPER_WINDOWS if windows is None else windows
    if isinstance(windows, (str, bytes)) or not hasattr(windows, "__iter__"):
        raise TypeError("windows must be a list of (t0, t1) pairs; found "
                        f"{type(windows).__name__}")
    out = []
    for item in windows:
        try:
            t0, t1 = item
        except (TypeError, ValueError):
            raise TypeError(f"windows must be a list of (t0, t1) pairs; found {item!r}") from None
        m = _window(t, t0, t1)
        e_max = e_ckmax_literal(y_r[..., m], y_ck[..., m])
        rng = np.asarray(e_smax(s[..., m]))
        with np.errstate(divide="ignore", invalid="ignore"):
            perf = np.where(rng > 0, (1.0 - np.asarray(e_max) / rng) * 100.0, np.nan)  # (61)
        if s_hat is None:
            f_max = f_rms = math.nan
        else:
            f_max = max_abs_error(s[..., m], s_hat[..., m])
            f_rms = rms_error(s[..., m], s_hat[..., m])
        out.append(
            {
                "t0": float(t0),
                "t1": float(t1),
                "e_ckmax": e_max,
                "performance": _out(perf),
                "max_abs_error": max_abs_error(y_r[..., m], x_true[..., m]),
                "rms_error": rms_error(y_r[..., m], x_true[..., m]),
                "fault_max_error": f_max,
                "fault_rmse": f_rms,
            }
        )
    return out


def fault_rejection(timepts, x_sftc, x_faultfree, s, t0=0.2, t1=None):
    """Return how much of the sensor fault reaches the true position.

    Parameters
    ----------
    timepts : array_like, shape (T,)
        Sample times (s).
    x_sftc : array_like, shape (T,) or (N, T)
        True position of the faulty closed loop (with or without compensation).
    x_faultfree : array_like, shape (T,) or (N, T)
        True position of the same loop without fault.
    s : array_like, shape (T,) or (N, T)
        The sensor fault applied.
    t0, t1 : float
        Closed window (s); ``t1=None`` for the end of the record.

    Returns
    -------
    float or numpy.ndarray
        ``max |x_sftc - x_faultfree| / max |s|`` on the window: about 1 when the fault
        passes straight into the position (an uncompensated loop tracking the faulty
        measurement), 0 when it is removed.

    Raises
    ------
    ValueError
        If ``s`` is identically zero on the window (for some run).

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(5.0); s = np.array([0.0, 1.0, 1.0, 0.0, 0.0])
    >>> fault_rejection(t, -0.1 * s, np.zeros(5), s, t0=0.0)
    0.1
    """
    t = as_timepts(timepts)
    n = t.shape[0]
    x_sftc, x_ff = _pair("x_sftc", as_traj("x_sftc", x_sftc, n), "x_faultfree", x_faultfree)
    s = as_traj("s", s, n)
    m = _window(t, t0, t1)
    s_peak = np.max(np.abs(s[..., m]), axis=-1)
    if np.any(s_peak == 0):
        raise ValueError(
            "s must not be identically zero on the window "
            f"[{t0}, {t[-1] if t1 is None else t1}]; found max|s| = 0"
        )
    dev = np.max(np.abs(x_sftc[..., m] - x_ff[..., m]), axis=-1)
    return _out(dev / s_peak)


def tracking_rms(timepts, y_r, x, t0=0.0, t1=None):
    """Return the RMS tracking error ``y_r - x`` on ``[t0, t1]``.

    Examples
    --------
    >>> import numpy as np
    >>> tracking_rms(np.arange(4.0), np.ones(4), [1.0, 1.0, 0.0, 0.0], t0=2.0)
    1.0
    """
    t = as_timepts(timepts)
    y_r, x = _pair("y_r", as_traj("y_r", y_r, t.shape[0]), "x", x)
    m = _window(t, t0, t1)
    return rms_error(y_r[..., m], x[..., m])


def tracking_max(timepts, y_r, x, t0=0.0, t1=None):
    """Return the largest tracking error ``|y_r - x|`` on ``[t0, t1]``.

    Examples
    --------
    >>> import numpy as np
    >>> tracking_max(np.arange(4.0), np.ones(4), [1.0, 3.0, 0.0, 0.5], t0=2.0)
    1.0
    """
    t = as_timepts(timepts)
    y_r, x = _pair("y_r", as_traj("y_r", y_r, t.shape[0]), "x", x)
    m = _window(t, t0, t1)
    return max_abs_error(y_r[..., m], x[..., m])


# --------------------------------------------------------------------------- detection
def detection_delay(timepts, alarm, onset):
    """Return the time from the fault onset to the first alarm.

    Parameters
    ----------
    timepts : array_like, shape (T,)
        Sample times (s).
    alarm : array_like of bool, shape (T,) or (N, T)
        Alarm record (e.g. ``|r_k| > k`` of section 4.2).
    onset : float
        Fault onset time (s).

    Returns
    -------
    float or numpy.ndarray
        ``t_k - onset`` for the first sample ``t_k >= onset`` with an alarm (so 0 when
        the alarm is raised at the onset sample; the delay includes the grid offset if
        ``onset`` is between samples); ``nan`` if no alarm is raised at or after the
        onset. Alarms before the onset are ignored here (they are false alarms; see
        :func:`false_alarm_rate`), and alarms after the fault has ended still count.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(6) * 0.5
    >>> detection_delay(t, [1, 0, 0, 0, 1, 1], onset=1.0)
    1.0
    >>> detection_delay(t, np.zeros((2, 6), bool), onset=1.0).tolist()
    [nan, nan]
    """
    t = as_timepts(timepts)
    a = _alarm(alarm, t.shape[0])
    onset = real("onset", onset)
    valid = a & (t >= onset - TIME_TOL)
    first = np.argmax(valid, axis=-1)
    found = np.any(valid, axis=-1)
    delay = np.where(found, np.maximum(t[first] - onset, 0.0), np.nan)
    return _out(delay)


def clopper_pearson(successes, trials, level=0.95):
    """Exact (Clopper-Pearson) confidence interval of a binomial proportion.

    Parameters
    ----------
    successes, trials : int
        E.g. the alarms and the fault-free samples behind a false-alarm rate.
    level : float
        Confidence level in (0, 1).

    Returns
    -------
    (float, float)
        The interval; it assumes independent trials (alarms of a windowed or sequential
        test come in clusters, for which it is too narrow).

    Examples
    --------
    >>> lo, hi = clopper_pearson(15, 14_800)
    >>> round(lo, 5), round(hi, 5)
    (0.00057, 0.00167)
    """
    from scipy.stats import beta

    k, n = int(successes), int(trials)
    if n < 1 or not 0 <= k <= n:
        raise ValueError(f"need 0 <= successes <= trials and trials >= 1; found {k} of {n}")
    if not 0.0 < level < 1.0:
        raise ValueError(f"level must be in (0, 1); found {level!r}")
    a = (1.0 - level) / 2
    lo = float(beta.ppf(a, k, n - k + 1)) if k > 0 else 0.0
    hi = float(beta.ppf(1.0 - a, k + 1, n - k)) if k < n else 1.0
    return lo, hi


def false_alarm_rate(timepts, alarm, intervals, grace=0.0):
    """Return the false-alarm time per second of fault-free time.

    Parameters
    ----------
    timepts : array_like, shape (T,)
        Sample times (s), at least 2.
    alarm : array_like of bool, shape (T,) or (N, T)
        Alarm record.
    intervals : list of (float, float)
        Ground-truth fault intervals ``[t_on, t_off)`` (e.g. ``FaultSignal.intervals``);
        ``[]`` for a fault-free run.
    grace : float
        Time (s) after each ``t_off`` excluded from both the alarm time and the
        fault-free time (residuals take time to decay), >= 0.

    Returns
    -------
    float or numpy.ndarray
        Fraction in [0, 1]; ``nan`` if there is no fault-free time.

    Notes
    -----
    Each sample stands for the time until the next one (the last sample for the
    previous step), so on a uniform grid this is the fraction of fault-free samples
    that carry an alarm (:func:`false_alarm_counts` counts them).

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(10.0)
    >>> alarm = [1, 0, 0, 0, 1, 1, 1, 0, 0, 0]
    >>> false_alarm_rate(t, alarm, [(4.0, 7.0)])
    0.14285714285714285
    """
    t, a, free = _fault_free(timepts, alarm, intervals, grace)
    w = _durations(t)
    total = float(np.sum(w[free]))
    if total == 0:
        return _out(np.full(a.shape[:-1], np.nan))
    return _out(np.sum(np.where(a & free, w, 0.0), axis=-1) / total)


def _fault_free(timepts, alarm, intervals, grace):
    """``(t, alarm, fault-free mask)`` of :func:`false_alarm_rate` (internal)."""
    t = as_timepts(timepts)
    a = _alarm(alarm, t.shape[0])
    grace = real("grace", grace, nonneg=True)
    free = np.ones(t.shape, dtype=bool)
    for t_on, t_off in as_intervals(intervals):
        free &= ~_in_interval(t, t_on, t_off + grace)
    return t, a, free


def false_alarm_counts(timepts, alarm, intervals, grace=0.0):
    """Return the fault-free samples with an alarm and all fault-free samples, ``(k, n)``.

    The samples :func:`false_alarm_rate` measures (same arguments, same mask): on a
    uniform grid its rate is ``k / n`` (up to the rounding of the sample times); they
    are the binomial counts of :func:`clopper_pearson`.

    Returns
    -------
    (int or numpy.ndarray, int)
        ``k`` per run (an array of shape (N,) for an (N, T) alarm) and ``n``; ``n`` is 0
        where the rate is ``nan`` (no fault-free sample).

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(10.0)
    >>> false_alarm_counts(t, [1, 0, 0, 0, 1, 1, 1, 0, 0, 0], [(4.0, 7.0)])
    (1, 7)
    """
    _, a, free = _fault_free(timepts, alarm, intervals, grace)
    k = np.count_nonzero(a & free, axis=-1)
    return (int(k) if np.ndim(k) == 0 else k), int(np.count_nonzero(free))


def missed_detection(timepts, alarm, intervals):
    """Return whether some fault interval passes without any alarm.

    Parameters
    ----------
    timepts : array_like, shape (T,)
        Sample times (s).
    alarm : array_like of bool, shape (T,) or (N, T)
        Alarm record.
    intervals : list of (float, float)
        Ground-truth fault intervals ``[t_on, t_off)``. Intervals that hold no sample
        of ``timepts`` (e.g. beyond the record) are ignored.

    Returns
    -------
    bool or numpy.ndarray of bool
        True if for some interval no alarm sample lies in ``[t_on, t_off)``.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(10.0)
    >>> missed_detection(t, [0, 0, 1, 0, 0, 0, 0, 0, 0, 0], [(2.0, 4.0), (6.0, 8.0)])
    True
    >>> missed_detection(t, [0, 0, 0, 1, 0, 0, 0, 1, 0, 0], [(2.0, 4.0), (6.0, 8.0)])
    False
    """
    t = as_timepts(timepts)
    a = _alarm(alarm, t.shape[0])
    missed = np.zeros(a.shape[:-1], dtype=bool)
    for t_on, t_off in as_intervals(intervals):
        m = _in_interval(t, t_on, t_off)
        if np.any(m):
            missed |= ~np.any(a[..., m], axis=-1)
    return bool(missed) if missed.ndim == 0 else missed


def isolation_metrics(timepts, isolated, s, faulty, onset):
    """Isolation figures of one run: correct, time to isolate, accuracy.

    ``isolated`` (T,) int are the bank's decisions (-1 for none); ``s`` the fault,
    ``faulty`` the sensor it is on, ``onset`` its start (s). ``isolated_correctly``: the
    hypothesis named most often while the fault is nonzero is ``faulty``.

    Examples
    --------
    >>> t = np.arange(6) * 0.1
    >>> m = isolation_metrics(t, np.array([-1, -1, 2, 2, 2, -1]),
    ...                       np.array([0, 0, 1, 1, 1, 0.0]), 2, 0.2)
    >>> m["isolated_correctly"], m["time_to_isolate"], m["isolation_accuracy"]
    (True, 0.0, 1.0)
    """
    timepts = as_timepts(timepts)
    T = timepts.shape[0]
    isolated = np.asarray(isolated)
    if isolated.shape != (T,) or not np.issubdtype(isolated.dtype, np.integer):
        raise ValueError(f"isolated must be {T} ints (as timepts), -1 for none; found "
                         f"shape {isolated.shape}, dtype {isolated.dtype}")
    s = np.asarray(s, float)
    if s.shape != (T,):
        raise ValueError(f"s must have shape ({T},) (as timepts); found {s.shape}")
    if isinstance(faulty, bool) or not isinstance(faulty, (int, np.integer)) or faulty < 0:
        raise ValueError(f"faulty must be a sensor index, an int >= 0; found {faulty!r}")
    onset = real("onset", onset)
    on = (s != 0) & (timepts >= onset)
    iso_on = isolated[on]
    named = iso_on[iso_on >= 0]
    majority = int(np.bincount(named, minlength=faulty + 1).argmax()) if named.size else -1
    hit = np.flatnonzero((isolated == faulty) & (timepts >= onset))
    out = {
        "faulty_sensor": int(faulty),
        "isolated_correctly": bool(majority == faulty),
        "time_to_isolate": float(timepts[hit[0]] - onset) if hit.size else float("nan"),
        "isolation_accuracy": float(np.mean(iso_on == faulty)) if iso_on.size else float("nan"),
        "wrong_isolation": float(np.mean((isolated >= 0) & (isolated != faulty))),
    }
    return out
