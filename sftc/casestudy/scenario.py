"""The paper's simulation scenario: reference (57), sensor fault (58), disturbance.

Section 4.3 of the paper tracks the reference (57) for 15 s at ``Ts = 1 ms`` while the
position sensor suffers the additive fault (58), with or without an input disturbance
``d_k = 0.0045 random(2, t)``. The paper leaves three things undefined, settled here:

- **Endpoints of (58).** Adjacent pieces of (58) share their endpoints (e.g.
  ``2.945 <= t <= 3.9275`` and ``3.9275 <= t <= 7``). Here every piece is left-closed,
  right-open: at a breakpoint the *new* piece applies. So ``s(2.945)`` is
  ``0.75 sin(8 * 2.945) + 1``, ``s(7.25) = -0.7875`` and ``s(10) = 0``.
- **The gap of (58).** No piece covers ``(7.75, 8.75)`` s; with left-closed pieces the
  gap is ``[7.75, 8.75)``. Policies (argument ``gap``): ``"zero"`` (default) ``s = 0``;
  ``"hold"`` holds the value the previous piece reaches at 7.75 s
  (``-2.55 * 7.75 + 17.7 = -2.0625``); ``"interp"`` interpolates linearly from -2.0625
  at 7.75 s to the next piece's value at 8.75 s (``0.8125 * 8.75 - 6.034375 = 1.075``).
- **The disturbance.** "0.0045 random(2, t)" names no distribution, seed or input
  matrix. Here ``d_k = 0.0045 u_k`` with ``u_k`` i.i.d. uniform on [0, 1) from a seeded
  generator (MATLAB's ``rand`` convention); note its mean 0.00225 is not zero. Where
  ``d_k`` enters the plant (``D_d``) is the plant model's business.

Discontinuities of (58) with these conventions (left limit -> value at the breakpoint):

==========  ==========================  ======================================
t (s)       ``gap="zero"``              ``"hold"`` / ``"interp"``
==========  ==========================  ======================================
2.945       0 -> 0.250001               same
3.9275      1.003055 -> 0.75            same
7.0         continuous (0.75)           same
7.25        1.3875 -> -0.7875           same
7.75        -2.0625 -> 0                continuous (-2.0625)
8.75        0 -> 1.075                  -2.0625 -> 1.075 / continuous (1.075)
10.0        2.090625 -> 0               same
==========  ==========================  ======================================

Breakpoints are compared with a tolerance of 1e-9 s, so a grid ``k * dt`` that hits a
breakpoint only up to rounding takes the new piece at that sample.
"""

import numbers
from dataclasses import dataclass

import numpy as np

from .. import faults as _faults
from .._validate import as_generator, as_times, as_timepts, real
from ..faults import check_gap, paper_fault, paper_fault_intervals, paper_profile
from ..metrics import PAPER_WINDOWS

__all__ = [
    "reference",
    "paper_fault",
    "paper_fault_intervals",
    "paper_disturbance",
    "Scenario",
    "paper_scenario",
    "GAP_POLICIES",
    "PAPER_FAULT_BREAKPOINTS",
    "PAPER_WINDOWS",
]

#: policies for the gap [7.75, 8.75) s where (58) is undefined
GAP_POLICIES = _faults.GAP_POLICIES

#: breakpoints of (58) in seconds; the piece starting at each applies from it on
PAPER_FAULT_BREAKPOINTS = _faults.PAPER_FAULT_BREAKPOINTS



def reference(t):
    """Return the reference position (57), ``sin(0.85 t) + 1.5``.

    Parameters
    ----------
    t : float or array_like
        Time(s) in seconds.

    Returns
    -------
    float or numpy.ndarray
        ``y_r(t)``, same shape as ``t``.

    References
    ----------
    The paper, eq (57).

    Examples
    --------
    >>> reference(0.0)
    1.5
    >>> round(reference(1.0), 6)
    2.25128
    """
    arr, scalar = as_times(t)
    out = np.sin(0.85 * arr) + 1.5  # (57)
    return float(out) if scalar else out



def _n_runs(n_runs):
    if n_runs is None:
        return None
    if isinstance(n_runs, bool) or not isinstance(n_runs, numbers.Integral):
        raise TypeError(f"n_runs must be a positive int or None; found {type(n_runs).__name__}")
    if n_runs < 1:
        raise ValueError(f"n_runs must be a positive int; found {n_runs}")
    return int(n_runs)


def paper_disturbance(timepts, seed, amplitude=0.0045, n_runs=None):
    """Return the paper's input disturbance ``d_k = 0.0045 U[0, 1)``.

    Parameters
    ----------
    timepts : array_like, shape (T,)
        Sample times (s); only their number matters.
    seed : int, numpy.random.Generator or None
        Random source; see :func:`sftc.faults.as_generator`.
    amplitude : float
        Scale of the uniform samples (default the paper's 0.0045), >= 0.
    n_runs : int, optional
        Draw a batch of independent runs, shape (N, T). Run ``i`` is row ``i`` of one
        row-major draw, so run 0 equals the single-run draw with the same seed.

    Returns
    -------
    numpy.ndarray
        Shape (T,) or (n_runs, T).

    Notes
    -----
    The paper writes ``d_k = 0.0045 random(2, t)`` (section 4.3.3) without saying what
    ``random(2, t)`` is. This reads it as i.i.d. samples uniform on [0, 1) scaled by the
    amplitude, one per time step: mean ``amplitude / 2``, not zero-mean.

    Examples
    --------
    >>> import numpy as np
    >>> d = paper_disturbance(np.arange(1000) * 1e-3, seed=0)
    >>> d.shape, bool(0 <= d.min() and d.max() < 0.0045)
    ((1000,), True)
    >>> bool(np.array_equal(d, paper_disturbance(np.arange(1000) * 1e-3, seed=0)))
    True
    """
    t = as_timepts(timepts)
    amplitude = real("amplitude", amplitude, nonneg=True)
    n_runs = _n_runs(n_runs)
    shape = t.shape if n_runs is None else (n_runs, t.shape[0])
    return amplitude * as_generator(seed).random(shape)


@dataclass(frozen=True)
class Scenario:
    """The paper's tracking scenario on a uniform sample grid.

    Parameters
    ----------
    dt : float
        Sampling time (s); the paper's ``T_s = 1 ms``.
    t_final : float
        Final time (s), a multiple of ``dt``.
    gap : {"zero", "hold", "interp"}
        Gap policy of the fault (58); see :func:`paper_fault`.
    disturbance : bool
        Whether the input disturbance is on (``d_k = 0`` otherwise, Table 2; on,
        Table 3).
    disturbance_amplitude : float
        Amplitude of the uniform disturbance; see :func:`paper_disturbance`.
    seed : int
        Seed of the disturbance and the measurement noise (>= 0).
    measurement_noise : float
        Standard deviation of white Gaussian measurement noise (0: none, as in the
        paper).

    See Also
    --------
    paper_scenario : The paper's scenario (57)-(58).
    simulate_closed_loop : Run a scenario in closed loop.

    Notes
    -----
    The grid is ``timepts[k] = k dt`` for ``k = 0, ..., n - 1`` with
    ``n = round(t_final / dt) + 1``, so both ends are included (15 001 samples for the
    paper). The disturbance is ``paper_disturbance(timepts, seed)``; the noise uses an
    independent stream, ``SeedSequence(seed, spawn_key=(1,))``. Both are reproducible.

    The signal methods are :meth:`reference`, :meth:`fault`,
    :meth:`disturbance_signal` and :meth:`noise` (the disturbance method cannot be
    called ``disturbance``: that name is the on/off flag), or all at once
    :meth:`signals`.

    Examples
    --------
    >>> sc = paper_scenario(disturbance=True)
    >>> sc.timepts.shape, float(sc.timepts[-1])
    ((15001,), 15.0)
    >>> round(float(sc.fault()[5000]), 4), round(float(sc.reference()[0]), 4)
    (0.75, 1.5)
    >>> bool(sc.disturbance_signal().max() < 0.0045), float(sc.noise().max())
    (True, 0.0)
    """

    dt: float = 1e-3
    t_final: float = 15.0
    gap: str = "zero"
    disturbance: bool = False
    disturbance_amplitude: float = 0.0045
    seed: int = 0
    measurement_noise: float = 0.0

    def __post_init__(self):
        dt = real("dt", self.dt, positive=True)
        t_final = real("t_final", self.t_final, positive=True)
        steps = t_final / dt
        if abs(steps - round(steps)) > 1e-6 * max(1.0, steps):
            raise ValueError(
                f"t_final must be a multiple of dt={dt}; found t_final={t_final} "
                f"(t_final/dt = {steps})"
            )
        check_gap(self.gap)
        if not isinstance(self.disturbance, (bool, np.bool_)):
            raise TypeError(
                f"disturbance must be a bool; found {type(self.disturbance).__name__}"
            )
        if isinstance(self.seed, bool) or not isinstance(self.seed, numbers.Integral):
            raise TypeError(f"seed must be an int; found {type(self.seed).__name__}")
        if self.seed < 0:
            raise ValueError(f"seed must be a non-negative int; found {self.seed}")
        amp = real("disturbance_amplitude", self.disturbance_amplitude, nonneg=True)
        std = real("measurement_noise", self.measurement_noise, nonneg=True)
        for name, value in (
            ("dt", dt),
            ("t_final", t_final),
            ("disturbance", bool(self.disturbance)),
            ("seed", int(self.seed)),
            ("disturbance_amplitude", amp),
            ("measurement_noise", std),
        ):
            object.__setattr__(self, name, value)

    @property
    def n_samples(self):
        """Number of samples, ``round(t_final / dt) + 1``.

        Examples
        --------
        >>> Scenario(dt=0.1, t_final=1.0).n_samples
        11
        """
        return int(round(self.t_final / self.dt)) + 1

    @property
    def timepts(self):
        """Sample times ``k dt``, ``k = 0 .. n_samples - 1`` (s).

        Examples
        --------
        >>> Scenario(dt=0.5, t_final=2.0).timepts.tolist()
        [0.0, 0.5, 1.0, 1.5, 2.0]
        """
        return self.dt * np.arange(self.n_samples)

    def reference(self):
        """Return the reference (57) on the grid, shape (T,).

        Examples
        --------
        >>> Scenario(dt=0.5, t_final=1.0).reference().round(4).tolist()
        [1.5, 1.9123, 2.2513]
        """
        return reference(self.timepts)

    def fault(self):
        """Return the sensor fault (58) on the grid, shape (T,).

        Examples
        --------
        >>> Scenario(dt=2.0, t_final=8.0, gap="hold").fault().round(4).tolist()
        [0.0, 0.0, 0.75, 0.75, -2.0625]
        """
        return paper_fault(self.timepts, gap=self.gap)

    def fault_signal(self):
        """Return the fault (58) as a :class:`sftc.faults.FaultSignal`.

        Examples
        --------
        >>> Scenario().fault_signal().intervals
        [(2.945, 7.75), (8.75, 10.0)]
        """
        return paper_profile(self.timepts, gap=self.gap)

    def disturbance_signal(self, n_runs=None):
        """Return ``d_k`` on the grid, shape (T,) or (n_runs, T).

        Zeros when ``disturbance`` is False; see :func:`paper_disturbance`.

        Examples
        --------
        >>> Scenario(disturbance=True).disturbance_signal(n_runs=2).shape
        (2, 15001)
        >>> float(Scenario().disturbance_signal().max())
        0.0
        """
        n = _n_runs(n_runs)
        if not self.disturbance:
            shape = (self.n_samples,) if n is None else (n, self.n_samples)
            return np.zeros(shape)
        return paper_disturbance(
            self.timepts, self.seed, amplitude=self.disturbance_amplitude, n_runs=n
        )

    def noise(self, n_runs=None):
        """Return the measurement noise, shape (T,) or (n_runs, T).

        White Gaussian with standard deviation ``measurement_noise`` (zeros if 0).

        Examples
        --------
        >>> sc = Scenario(measurement_noise=0.01, seed=1)
        >>> bool(abs(sc.noise().std() - 0.01) < 1e-3)
        True
        """
        n = _n_runs(n_runs)
        shape = (self.n_samples,) if n is None else (n, self.n_samples)
        if self.measurement_noise == 0:
            return np.zeros(shape)
        rng = np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=(1,)))
        return rng.normal(0.0, self.measurement_noise, size=shape)

    def signals(self, n_runs=None):
        """Return all signals of the scenario as a dict.

        Keys ``timepts``, ``reference``, ``fault``, ``disturbance`` and ``noise``.

        Examples
        --------
        >>> sorted(Scenario(t_final=1.0).signals())
        ['disturbance', 'fault', 'noise', 'reference', 'timepts']
        """
        return {
            "timepts": self.timepts,
            "reference": self.reference(),
            "fault": self.fault(),
            "disturbance": self.disturbance_signal(n_runs),
            "noise": self.noise(n_runs),
        }


_SCENARIO_FIELDS = (
    "dt",
    "t_final",
    "gap",
    "disturbance_amplitude",
    "seed",
    "measurement_noise",
)


def paper_scenario(disturbance=False, **kw):
    """Return the paper's scenario (section 4.3.3).

    Parameters
    ----------
    disturbance : bool
        ``False`` for Table 2 (``d_k = 0``), ``True`` for Table 3.
    **kw
        Other :class:`Scenario` fields to override (``dt``, ``t_final``, ``gap``,
        ``disturbance_amplitude``, ``seed``, ``measurement_noise``).

    Returns
    -------
    Scenario

    Raises
    ------
    TypeError
        For a keyword that is not a :class:`Scenario` field.

    See Also
    --------
    Scenario : The scenario object.
    simulate_closed_loop : Run it in closed loop.

    Examples
    --------
    >>> paper_scenario().n_samples
    15001
    >>> paper_scenario(True, seed=3).seed
    3
    """
    unknown = sorted(set(kw) - set(_SCENARIO_FIELDS))
    if unknown:
        raise TypeError(
            f"paper_scenario() got unexpected keyword argument(s): {', '.join(unknown)}; "
            f"allowed: {', '.join(_SCENARIO_FIELDS)}"
        )
    return Scenario(disturbance=disturbance, **kw)
