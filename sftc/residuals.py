r"""The residual's law: its state-space model, steady covariance and the switch's threshold.

For a linear UIO (19) with measurement noise :math:`v_k \sim N(0, R)` (white) and an
optional white disturbance :math:`d_k \sim N(0, Q_d)` entering through ``Dd``, the
residual (55) :math:`r_k = y_k - \bar C\hat{\bar x}_k` obeys, whatever the input u and
whatever the fault of the observer's own hypothesis ``Fs``,

.. math::

    w_{k+1} = F w_k - L v_k + \Sigma\bar D_d d_k, \qquad
    r_k = \bar C w_k + (I - \bar C H) v_k,

with :math:`w_k = \bar e_k + H v_k` (the error (25) shifted by the noise that H feeds
through); the switch's residual ``y - C xhat`` is the same with ``[C, 0]`` for
:math:`\bar C` on fault-free data. The tests built on this law (chi2, CUSUM, GLR) are
:mod:`sftc.residual_tests`; the threshold of the switch (56) for a rate is
:func:`residual_threshold`.
"""

import numpy as np

from ._validate import as_matrix, check_choice, check_covariance

__all__ = ["residual_model", "residual_covariance", "residual_threshold", "whitener",
           "stationary_covariance", "linear_members", "check_noise_cov", "check_false_alarm"]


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
        opts = dict(maxpts=200_000 * p, abseps=1e-3 * alpha, releps=0)
        try:
            mvn = stats.multivariate_normal(np.zeros(p), corr, seed=seed, **opts)
        except TypeError:  # scipy < 1.16 does not forward them: the frozen law's attributes
            mvn = stats.multivariate_normal(np.zeros(p), corr, seed=seed)
            mvn.maxpts, mvn.abseps, mvn.releps = opts.values()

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


def linear_members(observer):
    """The linear observers (19) of ``observer`` (a UIO, or a bank's members)."""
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
    obs = linear_members(observer)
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


def stationary_covariance(F, Bv, Bd, R, Qd):
    """The steady covariance of ``w+ = F w + Bv v + Bd d``: solve the discrete Lyapunov equation P = F P F^T + Q by doubling (Smith):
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
    P = stationary_covariance(F, Bv, Bd, R, Qd)
    S = Cr @ P @ Cr.T + Dv @ R @ Dv.T
    return (S + S.T) / 2


def whitener(cov, rtol=1e-9):
    """``W`` (d x p) with ``W cov W^T = I_d``, d the numerical rank of ``cov``."""
    lam, U = np.linalg.eigh(cov)
    keep = lam > rtol * max(lam[-1], 1e-300)
    return (U[:, keep] / np.sqrt(lam[keep])).T
