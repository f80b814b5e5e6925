"""Sensor faults applied step by step: the ``sensor_fault`` hook of campaigns.

Part of :mod:`sftc.campaign`, which re-exports :class:`SensorFaultInjector`: it
implements :class:`sftc.simulate.SensorFaultHook` for :class:`sftc.faults.FaultSignal`
objects (additive, gain, stuck-at), so that :func:`sftc.simulate.simulate_closed_loop`
applies faults that depend on the true measurement exactly, inside the loop.
"""

import numpy as np


class SensorFaultInjector:
    """Apply fault signals to the measurement, step by step.

    This is the per-step form of :meth:`sftc.faults.FaultSignal.apply`, for use inside a closed
    loop where the true measurement ``y_k`` exists only at step k.

    Parameters
    ----------
    faults : sequence of FaultSignal
        One fault per run (N), all on the same grid (T samples); their modes may
        differ from run to run.
    Fs : array_like, shape (p, q)
        How the fault enters the measurement. Additive faults enter as ``Fs s_k``;
        gain and stuck-at faults (q = 1 only) act on the sensors where ``Fs`` is
        nonzero.

    Notes
    -----
    Per step (:meth:`step`), with ``y`` the healthy (noisy) measurement:
    additive ``y + Fs s_k``; gain ``y_i (1 + g_k)``; stuck ``y_i`` held at its value
    at the first sample of each active block (or at ``params["value"]``). It returns
    the equivalent additive fault ``pinv(Fs) (y_faulty - y)`` for the ground truth
    (``s_k`` itself for an additive fault). Runs of one mode give the same numbers in a
    batch of mixed modes as in a batch of their mode alone.

    Examples
    --------
    >>> import numpy as np
    >>> from sftc.faults import stuck_at
    >>> t = np.arange(5.0)
    >>> inj = SensorFaultInjector([stuck_at(t, t_on=2.0)], Fs=[[1.0]])
    >>> state = inj.start()
    >>> out = []
    >>> for k in range(5):
    ...     y, s, state = inj.step(k, np.array([[10.0 * k]]), state)
    ...     out.append(float(y[0, 0]))
    >>> out                                   # as FaultSignal.apply(10 t)
    [0.0, 10.0, 20.0, 20.0, 20.0]
    """

    def __init__(self, faults, Fs):
        from .._validate import as_matrix

        self.Fs = as_matrix("Fs", Fs)
        p, q = self.Fs.shape
        from ..faults import FaultSignal

        if isinstance(faults, (str, bytes)) or not hasattr(faults, "__iter__"):
            raise TypeError("faults must be a sequence of FaultSignal (one per run); found "
                            f"{type(faults).__name__}")
        faults = list(faults)
        if not faults:
            raise ValueError("faults must hold one FaultSignal per run; found none")
        for i, f in enumerate(faults):
            if not isinstance(f, FaultSignal):
                raise TypeError(f"faults[{i}] must be a FaultSignal; found "
                                f"{type(f).__name__}")
        modes = [f.mode for f in faults]
        kinds = sorted(set(modes))
        #: the faults' common mode, or "mixed"
        self.mode = kinds[0] if len(kinds) == 1 else "mixed"
        T = faults[0].values.shape[0]
        if any(f.values.shape[0] != T for f in faults):
            raise ValueError("all faults must have the same number of samples")
        other = [m for m in kinds if m != "additive"]
        if other and q != 1:
            raise ValueError(f"{other[0]} faults need a single fault channel (q = 1); "
                             f"found q = {q}")
        modes = np.array(modes)
        self._additive, self._gain = modes == "additive", modes == "gain"
        self._stuck = modes == "stuck"
        self.values = np.stack([f.values for f in faults])  # (N, T)
        self.N, self.T = self.values.shape
        self.channels = np.flatnonzero(np.any(self.Fs != 0, axis=1))
        self.Fs_pinv = np.linalg.pinv(self.Fs)
        value = [f.params.get("value") if f.mode == "stuck" else None for f in faults]
        self.stuck_value = np.array([np.nan if v is None else float(v) for v in value])
        # per step: masks instead of np.ix_ index grids (the same elements)
        self._on_channel = np.any(self.Fs != 0, axis=1)[None, :]  # (1, p)
        self._hold_measured = np.isnan(self.stuck_value)[:, None]  # (N, 1)

    def start(self):
        """Initial per-run state (the held values of stuck sensors).

        Examples
        --------
        >>> import numpy as np
        >>> from sftc.faults import stuck_at
        >>> t = np.arange(5.0)
        >>> inj = SensorFaultInjector([stuck_at(t, t_on=2.0)], Fs=[[1.0]])
        >>> state = inj.start()
        >>> sorted(state), state["hold"].shape, bool(state["active"].any())
        (['active', 'hold'], (1, 1), False)
        """
        return {"hold": np.full((self.N, self.Fs.shape[0]), np.nan),
                "active": np.zeros(self.N, bool)}

    def step(self, k, y, state):
        """Faulty measurement at step k.

        Returns ``(y_faulty (N, p), s_eq (N, q), state)``.

        Examples
        --------
        >>> import numpy as np
        >>> from sftc.faults import stuck_at
        >>> t = np.arange(5.0)
        >>> inj = SensorFaultInjector([stuck_at(t, t_on=2.0)], Fs=[[1.0]])
        >>> state = inj.start()
        >>> for k in range(4):
        ...     y, s, state = inj.step(k, np.array([[10.0 * k]]), state)
        >>> float(y[0, 0]), float(s[0, 0])        # held at 20, i.e. -10 additive
        (20.0, -10.0)
        """
        if not 0 <= k < self.T:  # O(1) checks: this runs at every step
            raise IndexError(f"k must be a step in [0, {self.T - 1}]; found {k!r}")
        if np.shape(y) != (self.N, self.Fs.shape[0]):
            raise ValueError(f"y must have shape ({self.N}, {self.Fs.shape[0]}) (runs, "
                             f"sensors); found {np.shape(y)}")
        v = self.values[:, k]
        if self.mode == "mixed":
            return self._step_mixed(v, y, state)
        if self.mode == "additive":
            yf = y + v[:, None] * self.Fs[:, 0] if self.Fs.shape[1] == 1 else y + \
                (v[:, None] * np.ones((1, self.Fs.shape[1]))) @ self.Fs.T
            return yf, np.repeat(v[:, None], self.Fs.shape[1], axis=1), state
        if self.mode == "gain":
            yf = np.array(y, dtype=float)
            ch = self.channels
            yf[:, ch] = y[:, ch] * (1.0 + v[:, None])
        else:
            y = np.asarray(y, dtype=float)
            active = v != 0
            state = {"hold": self._held(y, active, state), "active": active}
            # the sensors of Fs of the active runs read the held values
            yf = np.where(active[:, None] & self._on_channel, state["hold"], y)
        return yf, (yf - y) @ self.Fs_pinv.T, state

    def _held(self, y, active, state):
        """The held values after this step: set at the onsets of the ``active`` runs, in
        a new array (the state passed in stays as it was; internal)."""
        onset = active & ~state["active"]
        hold = state["hold"]
        if onset.any():
            fixed = np.where(self._hold_measured, y, self.stuck_value[:, None])
            hold = hold.copy()
            hold[onset] = fixed[onset]
        return hold

    def _step_mixed(self, v, y, state):
        """:meth:`step` of a batch of mixed modes (q = 1): each run's row gets the
        operations of a batch of its mode alone; whole-array operations selected per
        run by mode, which cost less than indexing the rows (internal)."""
        y = np.asarray(y, dtype=float)
        vc = v[:, None]
        on = self._on_channel
        yf = np.where(self._additive[:, None], y + vc * self.Fs[:, 0],
                      np.where(self._gain[:, None] & on, y * (1.0 + vc), y))
        active = self._stuck & (v != 0)
        hold = self._held(y, active, state)
        if active.any():
            yf = np.where(active[:, None] & on, hold, yf)
        s = np.where(self._additive[:, None], vc, (yf - y) @ self.Fs_pinv.T)
        return yf, s, {"hold": hold, "active": active}
