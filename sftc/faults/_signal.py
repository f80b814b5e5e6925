"""The fault signal on a sample grid, with its ground truth (:class:`FaultSignal`)."""

import math
from dataclasses import dataclass, field

import numpy as np

from .._validate import TIME_TOL, as_intervals, as_timepts, as_traj, real

__all__ = ["FaultSignal"]

_MODES = ("additive", "gain", "stuck")


def _active(timepts, t_on, t_off):
    """Mask of samples in ``[t_on, t_off)`` with the breakpoint tolerance (internal)."""
    mask = timepts >= t_on - TIME_TOL
    if t_off is not None and math.isfinite(t_off):
        mask &= timepts < t_off - TIME_TOL
    return mask


def _onset_window(timepts, t_on, t_off):
    """Check ``t_on`` / ``t_off`` against the grid; return ``(t_on, t_off)`` (internal)."""
    t_on = real("t_on", t_on)
    t_off = real("t_off", t_off, allow_none=True)
    if t_off is None:
        t_off = math.inf
    if t_off <= t_on:
        raise ValueError(f"t_off must be greater than t_on={t_on}; found t_off={t_off}")
    if t_on > timepts[-1] + TIME_TOL:
        raise ValueError(
            f"t_on must not be after the last sample {timepts[-1]} (the fault would "
            f"never be active); found t_on={t_on}"
        )
    if not np.any(_active(timepts, t_on, t_off)):
        raise ValueError(
            f"the interval [t_on, t_off) = [{t_on}, {t_off}) contains no sample of timepts"
        )
    return t_on, t_off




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
    >>> from sftc.faults import bias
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
        values = as_traj("values", self.values)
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
        intervals = as_intervals(self.intervals)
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
        >>> from sftc.faults import ramp
        >>> import numpy as np
        >>> t = np.arange(4.0)
        >>> ramp(t, t_on=1.0, slope=1.0).active_mask(t).tolist()
        [False, True, True, True]
        """
        t = as_timepts(timepts)
        mask = np.zeros(t.shape, dtype=bool)
        for t_on, t_off in self.intervals:
            mask |= _active(t, t_on, t_off)
        return mask

    def _check(self, y_true, timepts):
        y = as_traj("y_true", y_true, self.values.shape[0])
        if timepts is not None:
            t = as_timepts(timepts)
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
        >>> from sftc.faults import stuck_at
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
        >>> from sftc.faults import gain
        >>> import numpy as np
        >>> t = np.arange(4.0)
        >>> gain(t, t_on=2.0, factor=0.5).equivalent_additive(2 * np.ones(4)).tolist()
        [0.0, 0.0, -1.0, -1.0]
        """
        y = self._check(y_true, timepts)
        return self.apply(y) - y

