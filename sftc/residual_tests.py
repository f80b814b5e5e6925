"""Residual evaluation with derived thresholds: covariance, chi2, CUSUM and GLR tests.

For a linear UIO (19) with measurement noise :math:`v_k \\sim N(0, R)` (white) and an
optional white disturbance :math:`d_k \\sim N(0, Q_d)` entering through ``Dd``, the
residual (55) :math:`r_k = y_k - \\bar C\\hat{\\bar x}_k` obeys, whatever the input u and
whatever the fault of the observer's own hypothesis ``Fs``,

.. math::

    w_{k+1} = F w_k - L v_k + \\Sigma\\bar D_d d_k, \\qquad
    r_k = \\bar C w_k + (I - \\bar C H) v_k,

with :math:`w_k = \\bar e_k + H v_k` (the error (25) shifted by the noise that H feeds
through). The derivation uses the conditions (26): :math:`\\Sigma\\bar G = 0`,
:math:`L F_s = 0` and :math:`\\Sigma\\bar A - F\\Sigma - L\\bar C = 0`. Its steady-state
covariance is therefore exact (:func:`residual_covariance`):

.. math::

    P_w = F P_w F^T + L R L^T + \\Sigma\\bar D_d Q_d \\bar D_d^T\\Sigma^T, \\qquad
    \\mathrm{Cov}(r) = \\bar C P_w \\bar C^T + (I - \\bar C H) R (I - \\bar C H)^T

(a discrete Lyapunov equation; :math:`w_k` and :math:`v_k` are uncorrelated).

The tests act on the whitened residual :math:`\\rho_k = W r_k`, :math:`W = \\Lambda^{-1/2}U^T`
from :math:`\\mathrm{Cov}(r) = U\\Lambda U^T` (rank-revealing, d = rank):

``"chi2"``
    :math:`g_k = \\|\\rho_k\\|^2 \\sim \\chi^2_d` at every sample: threshold
    :math:`\\chi^2_{d, 1-\\beta}`.
``"cusum"``
    :math:`S_k = \\min(3h, \\max(0, S_{k-1} + \\|\\rho_k\\|^2 - d - \\nu))` (clipped at
    three times its threshold h so that it recovers after a large fault), drift
    :math:`\\nu = \\delta^2/2` for a design shift of :math:`\\delta` standard deviations
    (``shift``). Approximation: for i.i.d. increments, the stationary Lindley process has
    :math:`P(S > h) \\le e^{-\\theta h}` (Kingman's bound) with :math:`\\theta \\in (0, 1/2)`
    the root of :math:`(1 - 2\\theta)^{-d/2} e^{-\\theta(d + \\nu)} = 1`, so
    :math:`h = \\ln(1/\\beta)/\\theta`.
``"glr"``
    :math:`g_k = \\max_{1\\le n\\le M} \\|\\sum_{j=k-n+1}^{k}\\rho_j\\|^2 / n`: the
    generalised likelihood ratio for a change of the mean of unknown size and direction
    at an unknown time within the sliding window of M samples. Approximation (Brownian
    motion, Pickands/Siegmund): :math:`P(g > c^2) \\approx P(\\chi^2_d > c^2) +
    c^d e^{-c^2/2} \\ln M / (2^{d/2}\\Gamma(d/2))`.
``"fixed"``
    The paper's logic (56): :math:`\\|r_k\\|_\\infty > k` with a hand-set k (no noise model).

Every approximation assumes independent samples. The residual is not white in time (it is
filtered by F), so the approximations of the two sequential tests can be far off:
:func:`calibrate` then sets the thresholds by simulating the residual model above (exact
for linear observers) and reports how far off the approximation was.

Bank-level rate: a bank alarms when any member's statistic exceeds its threshold, and
``false_alarm`` is the per-sample probability of that on fault-free data. Thresholds are
first set per member at :math:`\\beta = \\alpha / h` (Bonferroni; an upper bound on the
bank's rate), then multiplied by one common factor so that the bank's rate equals
:math:`\\alpha`: for chi2 ``correction="exact"`` evaluates the exact joint Gaussian law of
all members' residuals at one sample (from the joint Lyapunov solution, 200 000 draws,
fixed seed); for the sequential tests :func:`calibrate` does it by simulation.
"""

from dataclasses import dataclass, field
import math

import numpy as np

from ._validate import as_int, as_matrix, check_choice, check_covariance, positive_scalar

__all__ = ["residual_covariance", "residual_threshold", "residual_model", "Detector", "Calibration",
           "calibrate", "chi2_threshold", "cusum_threshold", "glr_threshold", "TESTS",
           "check_false_alarm", "check_noise_cov", "roc", "glr_exceedance"]

TESTS = ("chi2", "cusum", "glr", "fixed")
CUSUM_CAP = 3.0
_EXACT_DRAWS = 200_000


def residual_threshold(observer, noise_cov, false_alarm, *, disturbance_cov=None,
                       residual="fault"):
    r"""The threshold k of the switch (56) for a stated false-alarm rate per sample.

    The switch alarms when :math:`\|r_k\|_\infty = \max_i |r_{k,i}| > k`. On a
    fault-free run with white measurement noise (and disturbance) the residual is
    stationary Gaussian with the exact covariance S of :func:`residual_covariance` (of
    *this* residual), and k solves

    .. math::

        P\bigl(\max_i |r_i| > k\bigr) = \alpha, \qquad r \sim N(0, S),

    so that the alarm is on at a rate alpha per sample (the samples are correlated in
    time, so alarms come in runs; ``hold=`` of the switch keeps compensation on through
    the gaps of a real fault's alarms).

    Parameters
    ----------
    observer : UnknownInputObserver
        A linear observer (19).
    noise_cov : array_like
        Covariance R of the white measurement noise (p x p; a scalar or vector means
        diagonal).
    false_alarm : float
        The rate alpha in (0, 1).
    disturbance_cov : array_like, optional
        Covariance of a white disturbance through the observer's ``Dd``.
    residual : {"fault", "paper"}
        The residual the switch tests (:mod:`sftc.detection`; default the switch's).

    Returns
    -------
    float
        k, in the units of y (one level for every channel: the switch compares the
        largest ``|r_i|`` with it).

    Notes
    -----
    One channel: :math:`k = \sigma\,\Phi^{-1}(1 - \alpha/2)`. Several: the box
    probability :math:`P(|r_i| \le k\ \forall i)` of the correlated Gaussian, by
    scipy's multivariate normal CDF (quasi Monte Carlo, fixed seed, absolute error
    below :math:`10^{-3}\alpha`), solved for k between the one-channel and the union
    (Bonferroni) bounds. A singular correlation (channels that are copies of each
    other) is evaluated by :math:`2^{21}` draws of the exact law, fixed seed. Channels
    whose residual variance is zero never alarm and are left out.

    Examples
    --------
    >>> import control as ct, numpy as np, sftc
    >>> sys = ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=0.1)
    >>> obs = sftc.design_uio(sys, Fs=[[1.0], [0.0]], region=sftc.Disk(0.0, 0.5))
    >>> k = sftc.residual_threshold(obs, noise_cov=1e-4, false_alarm=1e-3)
    >>> S = sftc.residual_covariance(obs, 1e-4, residual="fault")
    >>> bool(np.sqrt(S.diagonal().max()) * 3.29 < k < np.sqrt(S.diagonal().sum()) * 3.5)
    True
    """
    if getattr(observer, "members", None) is not None:
        raise TypeError("residual_threshold sets the switch (56) of one observer; a bank "
                        "sets its test's thresholds itself (UIOBank.configure)")
    alpha = check_false_alarm(false_alarm)
    S = residual_covariance(observer, noise_cov, disturbance_cov, residual=residual)
    return _box_quantile(S, alpha)


def _box_quantile(S, alpha, seed=0):
    """k with P(max_i |r_i| > k) = alpha for r ~ N(0, S) (see residual_threshold)."""
    from scipy import optimize, stats

    sd = np.sqrt(np.clip(np.diag(S), 0.0, None))
    keep = sd > 1e-12 * max(sd.max(), 1e-300)
    if not keep.any():
        raise ValueError("the residual has zero variance on every channel: no threshold "
                         "makes it alarm at a rate")
    S, sd = S[np.ix_(keep, keep)], sd[keep]
    p = sd.size
    one = stats.norm.isf(alpha / 2)
    if p == 1:
        return float(sd[0] * one)
    lo, hi = sd.max() * one, sd.max() * stats.norm.isf(alpha / (2 * p))
    corr = S / np.outer(sd, sd)
    if np.linalg.eigvalsh(corr).min() > 1e-8:
        mvn = stats.multivariate_normal(np.zeros(p), corr, seed=seed,
                                        maxpts=200_000 * p, abseps=1e-3 * alpha, releps=0)

        def exceed(k):
            return 1.0 - mvn.cdf(k / sd, lower_limit=-k / sd) - alpha
    else:  # copies of a channel: draws of the exact (singular) law
        w, V = np.linalg.eigh(S)
        z = np.random.default_rng(seed).standard_normal((2 ** 21, p))
        peak = np.abs(z @ (V * np.sqrt(np.clip(w, 0.0, None))).T).max(axis=1)
        return float(np.quantile(peak, 1.0 - alpha))
    if exceed(hi) > 0:  # the union bound is exact up to the CDF's error: take it
        return float(hi)
    return float(optimize.brentq(exceed, lo * (1 - 1e-9), hi, xtol=1e-10 * hi))


def check_false_alarm(false_alarm, name="false_alarm"):
    """``false_alarm`` as a float in (0, 1), else ValueError naming it."""
    if isinstance(false_alarm, bool) or not isinstance(false_alarm, (int, float, np.floating)):
        raise TypeError(f"{name} must be a probability per sample in (0, 1); found "
                        f"{type(false_alarm).__name__}")
    a = float(false_alarm)
    if not (0.0 < a < 1.0):
        raise ValueError(f"{name} must be a probability per sample in (0, 1); found {a}")
    return a


def _threshold_args(beta, df, drift=None, window=None):
    """Check the arguments of the threshold approximations (internal)."""
    check_false_alarm(beta, "beta")
    positive_scalar("df", df)
    if drift is not None:
        positive_scalar("drift", drift)
    if window is not None:
        as_int("window", window)


def check_noise_cov(noise_cov, p, name="noise_cov"):
    """A symmetric positive definite p x p matrix (a scalar or vector means diagonal)."""
    if noise_cov is None:
        raise TypeError(f"{name} is required: the covariance of the measurement noise "
                        f"({p} x {p}); found None")
    if isinstance(noise_cov, (bool, np.bool_)):
        raise TypeError(f"{name} must be a covariance ({p} x {p} matrix, or a variance); "
                        f"found bool")
    try:
        arr = np.asarray(noise_cov, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a covariance ({p} x {p} matrix, or a variance); "
                        f"found {type(noise_cov).__name__}") from None
    if arr.ndim == 0:
        arr = arr * np.eye(p)
    elif arr.ndim == 1 and arr.shape[0] == p:
        arr = np.diag(arr)
    R = as_matrix(name, arr, (p, p))
    return check_covariance(name, R)


def _members(observer):
    members = getattr(observer, "members", None)
    obs = list(members) if members is not None else [observer]
    from .observer import LipschitzUIO

    for o in obs:
        if isinstance(o, LipschitzUIO):
            raise TypeError("residual_covariance needs linear observers (19): the residual "
                            "model is exact only without phi; found a LipschitzUIO")
        if not hasattr(o, "F") or not hasattr(o, "descriptor"):
            raise TypeError("observer must be an UnknownInputObserver or a UIOBank; found "
                            f"{type(o).__name__}")
    return obs


def residual_model(observer, residual="paper"):
    """State-space model of the residual (55) driven by noise and disturbance.

    Returns ``(F, Bv, Bd, C, Dv)`` with ``w+ = F w + Bv v + Bd d``, ``r = C w + Dv v``;
    for a :class:`sftc.UIOBank` the members' models are stacked (block-diagonal F, the
    residuals ``[r_0; r_1; ...]``, one common v). ``residual="fault"``: the residual
    ``y - C xhat`` of the switch (56) (:mod:`sftc.detection`), on fault-free data; the
    same w with ``[C, 0]`` in place of ``C_bar`` (``r = [C, 0] w + (I - [C, 0] H) v``).

    Examples
    --------
    >>> import control as ct, sftc
    >>> from sftc.residual_tests import residual_model
    >>> sys = ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=0.1)
    >>> obs = sftc.design_uio(sys, Fs=[[1.0], [0.0]], region=sftc.Disk(0.0, 0.5))
    >>> [m.shape for m in residual_model(obs)]
    [(2, 2), (2, 2), (2, 0), (2, 2), (2, 2)]
    """
    check_choice("residual", residual, ("paper", "fault"))
    obs = _members(observer)
    Fs_, Bv, Bd, Cr, Dv = [], [], [], [], []
    for o in obs:
        aug = o.descriptor
        Fs_.append(o.F)
        Bv.append(-o.L)
        Bd.append(o.Sigma @ aug.Dd)
        C = aug.C if residual == "paper" else np.hstack(
            [aug.plant_C, np.zeros((aug.noutputs, aug.nfaults))])
        Cr.append(C)
        Dv.append(np.eye(aug.noutputs) - C @ o.H)
    from scipy.linalg import block_diag

    nd = {b.shape[1] for b in Bd}
    Bd = np.vstack(Bd) if len(nd) == 1 else block_diag(*Bd)
    return block_diag(*Fs_), np.vstack(Bv), Bd, block_diag(*Cr), np.vstack(Dv)


def _state_covariance(F, Bv, Bd, R, Qd):
    """Solve the discrete Lyapunov equation P = F P F^T + Q by doubling (Smith):
    P = sum_k F^k Q F^kT, summed in 2^j blocks. Unlike the Kronecker solve it stays
    accurate when F has large entries (the UIO's L1 often does)."""
    rho = np.max(np.abs(np.linalg.eigvals(F))) if F.size else 0.0
    if rho >= 1.0:
        raise ValueError("the observer's error dynamics F must be stable (|eig| < 1) for a "
                         f"steady-state residual covariance; found spectral radius {rho:.6g}")
    Q = Bv @ R @ Bv.T
    if Qd is not None:
        Q = Q + Bd @ Qd @ Bd.T
    P, Ak = (Q + Q.T) / 2, F.copy()
    for _ in range(200):
        P = P + Ak @ P @ Ak.T
        Ak = Ak @ Ak
        if np.abs(Ak).max() < 1e-17 * max(1.0, np.abs(F).max()):
            break
    else:  # pragma: no cover - needs a spectral radius within 1e-60 of 1
        raise ValueError("the Lyapunov doubling did not converge in 200 steps; found "
                         f"spectral radius {rho:.12g}")
    res = np.abs(F @ P @ F.T + Q - P).max()
    if res > 1e-8 * max(np.abs(P).max(), 1e-300):
        raise ValueError(f"the Lyapunov solution is inaccurate (residual {res:.3g} against "
                         f"||P|| = {np.abs(P).max():.3g}): F is too ill-conditioned")
    return (P + P.T) / 2


def residual_covariance(observer, noise_cov, disturbance_cov=None, *, residual="paper"):
    """Steady-state covariance of the residual (55) of a UIO or of a UIO bank.

    Parameters
    ----------
    observer : UnknownInputObserver or UIOBank
        A linear observer (19), or a bank (then the joint covariance of the stacked
        members' residuals ``[r_0; r_1; ...]``, h p x h p; its diagonal blocks are the
        members').
    noise_cov : array_like
        Covariance R of the white measurement noise, p x p positive definite (a scalar
        or a vector means a diagonal matrix).
    disturbance_cov : array_like, optional
        Covariance of a white disturbance d entering through the observer's ``Dd``.
    residual : {"paper", "fault"}
        The residual (55) (default), or the switch's ``y - C xhat`` on fault-free data
        (:func:`residual_model`).

    Returns
    -------
    ndarray

    Raises
    ------
    ValueError
        ``noise_cov`` not positive definite, wrong shapes, an unstable F.
    TypeError
        A nonlinear (Lipschitz) observer: the model below is exact only for (19).

    Notes
    -----
    With :math:`w_k = \\bar e_k + H v_k`,

    .. math::

        P_w = F P_w F^T + L R L^T + \\Sigma\\bar D_d Q_d\\bar D_d^T\\Sigma^T,\\qquad
        \\mathrm{Cov}(r) = \\bar C P_w\\bar C^T + (I - \\bar C H) R (I - \\bar C H)^T .

    Exact for the linear observer on the linear model: the residual depends on neither u
    nor the fault of the observer's own ``Fs`` (see the module docstring).

    Examples
    --------
    A dead-beat observer: the residual is a finite combination of noise samples.

    >>> import control as ct, numpy as np, sftc
    >>> sys = ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=0.1)
    >>> obs = sftc.design_uio(sys, Fs=[[1.0], [0.0]], region=sftc.Disk(0.0, 0.5))
    >>> S = sftc.residual_covariance(obs, noise_cov=0.01)
    >>> S.shape, bool(np.all(np.linalg.eigvalsh(S) > -1e-12))
    ((2, 2), True)
    """
    F, Bv, Bd, Cr, Dv = residual_model(observer, residual)
    p = Bv.shape[1]
    R = check_noise_cov(noise_cov, p)
    Qd = None
    if disturbance_cov is not None:
        nd = Bd.shape[1]
        if nd == 0:
            raise ValueError("disturbance_cov was given but the observer has no Dd "
                             "(design it with Dd=...); found Dd with 0 columns")
        if isinstance(disturbance_cov, (bool, np.bool_, str, bytes)):
            raise TypeError(f"disturbance_cov must be a covariance ({nd} x {nd} matrix, or "
                            f"a variance); found {type(disturbance_cov).__name__}")
        Qd = as_matrix("disturbance_cov", np.atleast_2d(disturbance_cov) if np.ndim(
            disturbance_cov) < 2 else disturbance_cov, (nd, nd))
        check_covariance("disturbance_cov", Qd, definite=False)
    P = _state_covariance(F, Bv, Bd, R, Qd)
    S = Cr @ P @ Cr.T + Dv @ R @ Dv.T
    return (S + S.T) / 2


def whitener(cov, rtol=1e-9):
    """``W`` (d x p) with ``W cov W^T = I_d``, d the numerical rank of ``cov``."""
    lam, U = np.linalg.eigh(cov)
    keep = lam > rtol * max(lam[-1], 1e-300)
    return (U[:, keep] / np.sqrt(lam[keep])).T


# ------------------------------------------------------------------ approximations
def chi2_threshold(beta, df):
    """Per-sample chi2 threshold: ``P(chi2_df > h) = beta``.

    Examples
    --------
    >>> round(chi2_threshold(0.05, 1), 4)
    3.8415
    """
    from scipy.stats import chi2

    _threshold_args(beta, df)
    return float(chi2.isf(beta, df))


def _cusum_theta(df, drift):
    from scipy.optimize import brentq

    # log E exp(theta (X - df - drift)) = -df/2 log(1 - 2 theta) - theta (df + drift)
    f = lambda th: -0.5 * df * math.log1p(-2 * th) - th * (df + drift)  # noqa: E731
    return brentq(f, 1e-12, 0.5 - 1e-12, xtol=1e-14, maxiter=200)


def cusum_threshold(beta, df, drift):
    """CUSUM threshold from Kingman's bound ``P(S > h) <= exp(-theta h)``.

    Examples
    --------
    >>> h = cusum_threshold(1e-3, 2, 0.5)
    >>> 10 < h < 40
    True
    """
    _threshold_args(beta, df, drift=drift)
    return math.log(1.0 / beta) / _cusum_theta(df, drift)


def glr_exceedance(c2, df, window):
    """Approximate ``P(g_k > c2)`` of the windowed GLR for i.i.d. N(0, I_df) samples.

    Examples
    --------
    >>> round(glr_exceedance(20.0, 2, 50), 5)
    0.00182
    """
    from scipy.stats import chi2

    c = math.sqrt(c2)
    tail = c ** df * math.exp(-c2 / 2) / (2 ** (df / 2) * math.gamma(df / 2))
    return float(chi2.sf(c2, df)) + tail * math.log(window)


def glr_threshold(beta, df, window):
    """GLR threshold c^2 with ``glr_exceedance`` equal to ``beta``.

    Examples
    --------
    >>> c2 = glr_threshold(1e-3, 1, 50)
    >>> round(glr_exceedance(c2, 1, 50), 6)
    0.001
    """
    from scipy.optimize import brentq

    _threshold_args(beta, df, window=window)
    lo = chi2_threshold(beta, df)
    hi = lo + 10.0
    while glr_exceedance(hi, df, window) > beta:
        hi *= 2
    return brentq(lambda c2: math.log(glr_exceedance(c2, df, window)) - math.log(beta),
                  lo, hi, xtol=1e-10, maxiter=200)


# ------------------------------------------------------------------ the detector
@dataclass
class Calibration:
    """Thresholds of a bank's test calibrated by simulation (see :func:`calibrate`).

    Attributes
    ----------
    test : str
    false_alarm : float
        The target bank-level rate per sample.
    thresholds : ndarray
        Calibrated per-member thresholds (h,).
    approximate : ndarray
        The documented approximation's thresholds (Bonferroni over the members).
    approximate_rate : float
        The bank-level rate measured with ``approximate`` on the same simulation.
    factor : float
        ``thresholds / approximate``.
    runs, length, seed, burn_in : int
        The simulation: ``runs`` records of ``length`` samples, the first ``burn_in``
        discarded (the sequential statistics start at 0).
    options : dict
        The test options (``shift``, ``window``).

    Examples
    --------
    >>> cal = Calibration("glr", 1e-2, np.array([9.0]), np.array([10.0]), 4e-3, 0.9,
    ...                   10, 1000, 0, 100, {"window": 20})
    >>> cal.approximation_ok, cal.note().split(":")[0]
    (False, 'glr thresholds calibrated by simulation')
    """

    test: str
    false_alarm: float
    thresholds: np.ndarray
    approximate: np.ndarray
    approximate_rate: float
    factor: float
    runs: int
    length: int
    seed: int
    burn_in: int
    options: dict = field(default_factory=dict)

    @property
    def approximation_ok(self):
        """True when the approximation's measured rate is within [1/2, 2] x target.

        Examples
        --------
        >>> Calibration("cusum", 1e-2, np.ones(1), np.ones(1), 1.5e-2, 1.0, 1, 1, 0, 0
        ...             ).approximation_ok
        True
        """
        return 0.5 <= self.approximate_rate / self.false_alarm <= 2.0

    def note(self):
        """One sentence saying how the thresholds were set and how far off the
        approximation was.

        Examples
        --------
        >>> Calibration("cusum", 1e-2, np.ones(1), np.ones(1), 1.5e-2, 1.0, 4, 100, 0, 10
        ...             ).note()[:40]
        'cusum thresholds calibrated by simulatio'
        """
        ok = "within" if self.approximation_ok else "OFF BY MORE THAN"
        return (f"{self.test} thresholds calibrated by simulation: {self.runs} fault-free "
                f"records of {self.length} samples (seed {self.seed}, first {self.burn_in} "
                f"discarded); the documented approximation gives a bank rate of "
                f"{self.approximate_rate:.3g} against the target {self.false_alarm:.3g} "
                f"({ok} 2x); thresholds scaled by {self.factor:.3g}")


def stat_options(test, shift, window):
    opts = {}
    if test == "cusum":
        opts["shift"] = positive_scalar("shift", shift)
    if test == "glr":
        if isinstance(window, bool) or not isinstance(window, (int, np.integer)) or window < 1:
            raise ValueError(f"window must be a positive integer (samples); found {window!r}")
        opts["window"] = int(window)
    return opts


class Detector:
    """Statistics and thresholds of one test over the members of a bank.

    Normally made by :meth:`sftc.UIOBank.detector`. ``whiteners`` is the list of the
    members' W (d_i x p); :meth:`statistics` maps residual records (N, h, p, T) to
    statistics (N, h, T), :meth:`start` and :meth:`step` do the same one sample at a time
    (the closed loop); a member fires when its statistic exceeds its threshold.

    Examples
    --------
    >>> det = Detector("glr", [np.eye(1)], [9.0], {"window": 3})
    >>> r = np.zeros((1, 1, 1, 4)); r[..., 1:] = 2.0     # a step of 2 std from k = 1
    >>> det.statistics(r)[0, 0]                          # ||sum of the last n||^2 / n
    array([ 0.,  4.,  8., 12.])
    """

    def __init__(self, test, whiteners, thresholds, options):
        self.test = test
        self.W = whiteners
        self.df = np.array([w.shape[0] for w in whiteners])
        self.thresholds = np.asarray(thresholds, float)
        self.options = options
        self.drift = 0.5 * options.get("shift", 1.0) ** 2
        # the CUSUM is clipped at CUSUM_CAP x its threshold: after a large fault it falls
        # back below the threshold within (CUSUM_CAP - 1) h / drift samples instead of
        # (fault / noise)^2 / drift; on fault-free data it hardly ever reaches the cap
        self.cap = CUSUM_CAP * self.thresholds if test == "cusum" else None

    @property
    def nmembers(self):
        """Number of members h.

        Examples
        --------
        >>> Detector("chi2", [np.eye(1)] * 2, [1.0, 3.0], {}).nmembers
        2
        """
        return len(self.W)

    def _rho(self, r, i):
        # r: (..., p) -> (..., d_i)
        return r @ self.W[i].T

    # records: R has shape (N, h, p, T)
    def statistics(self, R):
        """Statistics of whole records, R (N, h, p, T) -> (N, h, T).

        Examples
        --------
        >>> det = Detector("chi2", [np.eye(2)], [9.0], {})
        >>> det.statistics(np.ones((1, 1, 2, 3)))
        array([[[2., 2., 2.]]])
        """
        N, h, p, T = R.shape
        G = np.empty((N, h, T))
        for i in range(h):
            if self.test == "fixed":
                G[:, i] = np.max(np.abs(R[:, i]), axis=1)
                continue
            rho = np.einsum("dp,npt->ndt", self.W[i], R[:, i])
            if self.test == "chi2":
                G[:, i] = np.sum(rho ** 2, axis=1)
            elif self.test == "cusum":
                x = np.sum(rho ** 2, axis=1) - self.df[i] - self.drift
                S = np.zeros(N)
                cap = self.cap[i]
                for k in range(T):
                    S = np.minimum(np.maximum(0.0, S + x[:, k]), cap)
                    G[:, i, k] = S
            else:
                G[:, i] = _glr_records(rho, self.options["window"])
        return G

    # stepping: state per run
    def start(self, N):
        """Initial statistic state for N runs.

        Examples
        --------
        >>> Detector("cusum", [np.eye(2)], [9.0], {"shift": 1.0}).start(3).shape
        (3, 1)
        """
        if self.test == "cusum":
            return np.zeros((N, self.nmembers))
        if self.test == "glr":
            M = self.options["window"]
            return [np.zeros((N, M, d)) for d in self.df]
        return None

    def step(self, state, r):
        """One sample: r (N, h, p) -> (statistics (N, h), next state).

        Examples
        --------
        >>> det = Detector("cusum", [np.eye(1)], [9.0], {"shift": 1.0})
        >>> g, state = det.step(det.start(1), np.full((1, 1, 1), 2.0))
        >>> g                               # 2^2 - d - drift = 4 - 1 - 0.5
        array([[2.5]])
        """
        N, h, _ = r.shape
        g = np.empty((N, h))
        if self.test == "fixed":
            return np.max(np.abs(r), axis=2), state
        if self.test == "glr":
            new = []
            for i in range(h):
                buf = np.concatenate([self._rho(r[:, i], i)[:, None], state[i][:, :-1]], 1)
                cs = np.cumsum(buf, axis=1)  # sums of the last n = 1..M samples
                n = np.arange(1, buf.shape[1] + 1)
                g[:, i] = np.max(np.sum(cs ** 2, axis=2) / n, axis=1)
                new.append(buf)
            return g, new
        for i in range(h):
            g[:, i] = np.sum(self._rho(r[:, i], i) ** 2, axis=1)
        if self.test == "chi2":
            return g, state
        S = np.minimum(np.maximum(0.0, state + g - self.df - self.drift), self.cap)
        return S, S

    def fires(self, g):
        """True where a statistic exceeds its member's threshold.

        Examples
        --------
        >>> Detector("chi2", [np.eye(1)] * 2, [1.0, 3.0], {}).fires(np.array([[2.0, 2.0]]))
        array([[ True, False]])
        """
        return g > self.thresholds


def _glr_records(rho, M):
    """max_{1<=n<=min(M, k+1)} ||sum of the last n rho||^2 / n, rho (N, d, T) -> (N, T).

    Equal to the stepping form, whose buffer starts at zero: there a window longer than
    the record so far has the same sum divided by a larger n."""
    N, d, T = rho.shape
    cs = np.concatenate([np.zeros((N, d, 1)), np.cumsum(rho, axis=2)], axis=2)
    g = np.zeros((N, T))
    for n in range(1, min(M, T) + 1):
        seg = np.sum((cs[:, :, n:] - cs[:, :, :-n]) ** 2, axis=1) / n  # ends k = n-1..T-1
        np.maximum(g[:, n - 1:], seg, out=g[:, n - 1:])
    return g


def approximate_thresholds(test, df, false_alarm, options):
    """The documented approximation, Bonferroni over the h members (beta = alpha / h)."""
    h = len(df)
    beta = false_alarm / h
    if test == "chi2":
        return np.array([chi2_threshold(beta, d) for d in df])
    if test == "cusum":
        drift = 0.5 * options["shift"] ** 2
        return np.array([cusum_threshold(beta, d, drift) for d in df])
    return np.array([glr_threshold(beta, d, options["window"]) for d in df])


def exact_chi2_factor(joint_cov, whiteners, thresholds, false_alarm, seed=0,
                      draws=_EXACT_DRAWS):
    """Common factor c so that P(max_i g_i / thr_i > c) = alpha under the joint Gaussian."""
    rng = np.random.default_rng(seed)
    lam, U = np.linalg.eigh(joint_cov)
    lam = np.clip(lam, 0.0, None)
    X = (rng.standard_normal((draws, lam.size)) * np.sqrt(lam)) @ U.T
    p = whiteners[0].shape[1]
    ratio = np.max(np.stack([np.sum((X[:, i * p:(i + 1) * p] @ W.T) ** 2, axis=1) / thr
                             for i, (W, thr) in enumerate(zip(whiteners, thresholds))]),
                   axis=0)
    return float(np.quantile(ratio, 1.0 - false_alarm))


def simulate_residuals(observer, noise_cov, runs, length, seed, disturbance_cov=None):
    """Fault-free residual records of the members from the residual model, exact for the
    linear observer: (runs, h, p, length), each run starting in steady state."""
    F, Bv, Bd, Cr, Dv = residual_model(observer)
    p = Bv.shape[1]
    R = check_noise_cov(noise_cov, p)
    Qd = None if disturbance_cov is None else np.atleast_2d(disturbance_cov)
    P = _state_covariance(F, Bv, Bd, R, Qd)
    rng = np.random.default_rng(seed)

    def draw(cov, shape):
        lam, U = np.linalg.eigh(cov)
        return (rng.standard_normal(shape + (lam.size,)) * np.sqrt(np.clip(lam, 0, None))) \
            @ U.T

    w = draw(P, (runs,))
    V = draw(R, (length, runs))
    D = draw(Qd, (length, runs)) if Qd is not None else None
    out = np.empty((length, runs, Cr.shape[0]))
    FT, BvT, CrT, DvT = F.T, Bv.T, Cr.T, Dv.T
    for k in range(length):
        out[k] = w @ CrT + V[k] @ DvT
        w = w @ FT + V[k] @ BvT
        if D is not None:
            w = w + D[k] @ Bd.T
    h = Cr.shape[0] // p
    return out.reshape(length, runs, h, p).transpose(1, 2, 3, 0)


def calibrate(bank, noise_cov, false_alarm, test="cusum", *, runs=20, length=20_000,
              seed=0, shift=1.0, window=50, burn_in=None, disturbance_cov=None):
    """Calibrate a bank's thresholds by simulation of its fault-free residuals.

    Simulates ``runs`` records of ``length`` samples of the members' residuals from the
    residual model (exact for linear members, see :func:`residual_covariance`), computes
    the test statistics, and scales the approximate (Bonferroni) thresholds by the one
    common factor that makes the bank's per-sample rate equal ``false_alarm`` (the
    empirical 1 - alpha quantile of ``max_i g_i / h_i``).

    Parameters
    ----------
    bank : UIOBank
    noise_cov : array_like
        Measurement noise covariance R (p x p, positive definite).
    false_alarm : float
        Target bank-level false-alarm probability per sample, in (0, 1).
    test : {"chi2", "cusum", "glr"}
    runs, length, seed : int
        Size of the simulation and the seed of its generator.
    shift : float
        CUSUM design shift delta (whitened standard deviations; drift delta^2 / 2).
    window : int
        GLR window M (samples).
    burn_in : int, optional
        Samples discarded at the start of each record (default: 10 window for GLR, 500
        otherwise).
    disturbance_cov : array_like, optional
        White disturbance covariance (through the members' Dd).

    Returns
    -------
    Calibration

    Examples
    --------
    >>> import control as ct, sftc
    >>> from sftc.residual_tests import calibrate
    >>> sys = ct.ss([[0.9]], [[1.0]], [[1.0], [1.0], [1.0]], 0, dt=0.1)
    >>> bank = sftc.design_uio_bank(sys, region=sftc.Disk(0.0, 0.5))
    >>> cal = calibrate(bank, 0.01, 1e-2, "cusum", runs=4, length=3000, seed=1)
    >>> cal.thresholds.shape, cal.runs
    ((3,), 4)
    """
    if not hasattr(bank, "members") or not hasattr(bank, "_whiteners"):
        raise TypeError(f"bank must be a UIOBank; found {type(bank).__name__}")
    false_alarm = check_false_alarm(false_alarm)
    test = check_choice("test", test, ("chi2", "cusum", "glr"))
    opts = stat_options(test, shift, window)
    runs, length = as_int("runs", runs), as_int("length", length)
    burn_in = as_int("burn_in", burn_in, minimum=0, allow_none=True)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be an int >= 0; found {seed!r}")
    members = bank.members
    p = members[0].noutputs
    R = check_noise_cov(noise_cov, p)
    Ws = bank._whiteners(R, disturbance_cov)
    df = np.array([w.shape[0] for w in Ws])
    approx = approximate_thresholds(test, df, false_alarm, opts)
    if burn_in is None:
        burn_in = 10 * opts["window"] if test == "glr" else (0 if test == "chi2" else 500)
    if length <= burn_in + 1:
        raise ValueError(f"length must exceed burn_in + 1 = {burn_in + 1}; found {length}")
    res = simulate_residuals(bank, R, runs, length, seed, disturbance_cov)
    det = Detector(test, Ws, approx, opts)
    G = det.statistics(res)[:, :, burn_in:]
    ratio = np.max(G / approx[None, :, None], axis=1).ravel()
    factor = float(np.quantile(ratio, 1.0 - false_alarm))
    approx_rate = float(np.mean(ratio > 1.0))
    return Calibration(test, false_alarm, factor * approx, approx, approx_rate, factor,
                       int(runs), int(length), int(seed), int(burn_in), opts)


def _scores(name, value):
    """``value`` as a float array of finite numbers, else an error naming it."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be an array of numbers; found "
                        f"{type(value).__name__}") from None
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite; found a non-finite entry")
    return arr


def roc(free_scores, fault_scores, factors=None):
    """ROC of a bank test from one set of runs: detection against false-alarm rate.

    Parameters
    ----------
    free_scores : array_like, shape (N, T)
        Bank scores ``max_i g_i / h_i`` on fault-free records (after the burn-in).
    fault_scores : array_like, shape (N, T)
        Bank scores on faulty records over the detection horizon after the onset.
    factors : array_like, optional
        Threshold scale factors c (the bank alarms when its score exceeds c); default
        200 values spanning the scores.

    Returns
    -------
    dict
        ``false_alarm`` (per-sample rate on the fault-free records), ``detection`` (share
        of the faulty runs with an alarm within the horizon) and ``factors``, each (K,).

    Examples
    --------
    >>> import numpy as np
    >>> from sftc.residual_tests import roc
    >>> rng = np.random.default_rng(0)
    >>> curve = roc(rng.random((4, 1000)), 0.95 + rng.random((50, 5)), factors=[0.9, 2.0])
    >>> curve["false_alarm"].round(1), curve["detection"]
    (array([0.1, 0. ]), array([1., 0.]))
    """
    free = _scores("free_scores", free_scores)
    fault = _scores("fault_scores", fault_scores)
    if free.ndim != 2 or fault.ndim != 2:
        raise ValueError("free_scores and fault_scores must be 2-D (run, time); found "
                         f"shapes {free.shape} and {fault.shape}")
    for name, arr in (("free_scores", free), ("fault_scores", fault)):
        if arr.size == 0:
            raise ValueError(f"{name} must hold at least one run and sample; found shape "
                             f"{arr.shape}")
    peak = fault.max(axis=1)
    if factors is None:
        lo = max(min(np.quantile(free, 0.5), peak.min()), 1e-12)
        hi = max(free.max(), peak.max()) * 1.01
        factors = np.geomspace(lo, hi, 200)
    factors = _scores("factors", factors)
    if factors.ndim != 1 or factors.size == 0:
        raise ValueError("factors must be a non-empty 1-D array; found shape "
                         f"{factors.shape}")
    flat = np.sort(free.ravel())
    fa = 1.0 - np.searchsorted(flat, factors, side="right") / flat.size
    det = np.mean(peak[None, :] > factors[:, None], axis=1)
    return {"false_alarm": fa, "detection": det, "factors": factors}
