"""Time guards and failing-run isolation of campaign batches.

Part of :mod:`sftc.campaign`, which re-exports :class:`RunTimeout`.
"""

import time

import numpy as np


class RunTimeout(TimeoutError):
    """A task exceeded its time budget (``run_timeout`` of :func:`run_campaign`).

    Examples
    --------
    >>> isinstance(RunTimeout("task 3 took too long"), TimeoutError)
    True
    """


class _GuardedPlant:
    """Batched plant that stops failing runs only (internal).

    ``step`` tries the live runs as one batch; if that raises, it steps them one by one,
    and a run that raises alone is dead from then on: its state is frozen at its last
    value (finite, so that the controller and the estimators of the batch, which
    reject non-finite values, go on), its error and step are kept in :attr:`errors`
    ``{row: (k, exception)}`` and it is never stepped again; its result is a failure.
    The others continue (as a batch from the next step on).

    With a ``deadline`` (a ``time.perf_counter()`` value), every step first checks the
    clock and raises :class:`RunTimeout` once it is past: the time budget of a task is
    checked between simulation steps.
    """

    def __init__(self, plant, N, deadline=None):
        self._plant = plant
        self.errors = {}
        self._dead = np.zeros(N, bool)
        self._k = 0
        self._deadline = deadline
        for name in ("output", "position"):  # bound once: the loop calls them every step
            if hasattr(plant, name):
                setattr(self, name, getattr(plant, name))

    def __getattr__(self, name):
        return getattr(self._plant, name)

    def step(self, x, u, d):
        k, self._k = self._k, self._k + 1
        if self._deadline is not None and time.perf_counter() > self._deadline:
            raise RunTimeout(f"time budget exceeded at step {k}")
        if not self.errors:  # every run alive (the usual case): the batch, as it is
            try:
                return self._plant.step(x, u, d)
            except Exception:
                live = np.arange(x.shape[0])
        else:
            live = np.flatnonzero(~self._dead)
            if live.size == 0:
                return np.array(x, dtype=float)
            try:
                out = np.array(x, dtype=float)
                out[live] = self._plant.step(x[live], u[live], d[live])
                return out
            except Exception:
                pass
        out = np.array(x, dtype=float)
        for i in live:
            try:
                out[i] = self._plant.step(x[i:i + 1], u[i:i + 1], d[i:i + 1])[0]
            except Exception as exc:
                self._dead[i] = True
                self.errors[int(i)] = (k, exc)
        return out
