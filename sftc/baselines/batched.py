"""filterpy's Kalman-filter equations, vectorised across the runs of a campaign task.

The functions of this module perform, for N independent filters at once (states
``x`` (N, n), covariances ``P`` (N, n, n)), exactly the arithmetic of filterpy's

- :meth:`filterpy.kalman.ExtendedKalmanFilter.update` (:func:`ekf_update`): innovation
  covariance ``S = H P H^T + R``, its inverse, gain ``K = P H^T S^-1``, state
  ``x + K (z - h(x))`` and the Joseph-form covariance
  ``(I - K H) P (I - K H)^T + K R K^T``;
- :meth:`~filterpy.kalman.ExtendedKalmanFilter.predict` (:func:`ekf_predict`):
  ``x^- = f(x)`` (``F x + B u`` on a linear model) and ``P^- = F P F^T + Q``;
- :class:`filterpy.kalman.MerweScaledSigmaPoints` (:func:`merwe_weights`,
  :func:`sigma_points`): ``lambda = alpha^2 (n + kappa) - n``, weights
  ``Wm_0 = lambda / (n + lambda)``, ``Wc_0 = Wm_0 + 1 - alpha^2 + beta``,
  ``Wm_i = Wc_i = 1 / (2 (n + lambda))``, and the ``2 n + 1`` points ``x``,
  ``x + U_k``, ``x - U_k`` with ``U_k`` the rows of the upper Cholesky factor of
  ``(n + lambda) P`` (scipy's ``cholesky``, the default ``sqrt_method``: here
  the transposed lower factor of :func:`numpy.linalg.cholesky`, the same matrix);
- :func:`filterpy.kalman.unscented_transform` (:func:`unscented_transform`) and
  :meth:`filterpy.kalman.UnscentedKalmanFilter.predict` / ``update`` /
  ``cross_variance`` (:func:`ukf_predict`, :func:`ukf_update`): the prior from the
  transformed sigma points plus Q, after which the sigma points are redrawn from the
  prior (as filterpy's ``predict`` does); the update from the measurement sigma
  points, ``P_xz = sum_i Wc_i (X_i - x)(Z_i - z)^T``, ``K = P_xz S^-1`` and
  ``P - K S K^T`` (filterpy's UKF has no Joseph form).

Only the batched linear algebra is new (:func:`numpy.matmul` / :func:`numpy.linalg.inv`
/ :func:`numpy.linalg.cholesky` over stacks of small matrices): the tests run filterpy's
own objects on the same data and require agreement to 1e-9 per step, states and
covariances (``tests/test_batched_kalman.py``). The filter objects of
``sftc.baselines.kalman`` use these functions for their batch interface (the
campaigns' default, ``engine="batched"``) and filterpy's objects one per run with
``engine="filterpy"``.

Examples
--------
One predict/update cycle of two scalar random-walk filters:

>>> import numpy as np
>>> x, P = np.zeros((2, 1)), np.ones((2, 1, 1))
>>> H, R, Q = np.eye(1), np.eye(1), 0.5 * np.eye(1)
>>> x, P = ekf_update(x, P, H, R, np.array([[1.0], [3.0]]))
>>> x[:, 0].tolist(), P[:, 0, 0].tolist()
([0.5, 1.5], [0.5, 0.5])
>>> F = np.eye(1)
>>> x, P = ekf_predict(x @ F.T, P, F, Q)
>>> P[:, 0, 0].tolist()
[1.0, 1.0]
"""

import math
import numbers

import numpy as np

__all__ = ["BatchKalmanState", "live_rows", "row_index", "ekf_update", "ekf_predict", "merwe_weights", "sigma_points",
           "unscented_transform", "ukf_predict", "ukf_update"]


def _T(a):
    """Transpose of the last two axes (a stack of matrices), contiguous.

    numpy's stacked matmul is several times slower on a transposed view than on a
    contiguous copy of it.
    """
    return np.ascontiguousarray(np.swapaxes(a, -1, -2))


def _inv(S):
    """Inverses of a stack of small matrices (N, p, p).

    numpy's batched ``inv`` costs about 1 us per 2 x 2 matrix; the closed forms for
    p = 1 and p = 2 cost a few ns and agree with it (and with filterpy's ``inv``) to
    rounding.
    """
    p = S.shape[-1]
    if p == 1:
        return 1.0 / S
    if p == 2:
        a, b, c, d = S[:, 0, 0], S[:, 0, 1], S[:, 1, 0], S[:, 1, 1]
        det = a * d - b * c
        out = np.empty_like(S)
        out[:, 0, 0], out[:, 0, 1] = d / det, -b / det
        out[:, 1, 0], out[:, 1, 1] = -c / det, a / det
        return out
    return np.linalg.inv(S)


def ekf_update(x, P, H, R, z, hx=None):
    """Measurement update of N extended Kalman filters (filterpy's ``update``).

    Parameters
    ----------
    x : ndarray, shape (N, n)
        Prior states.
    P : ndarray, shape (N, n, n)
        Prior covariances.
    H : ndarray, shape (p, n) or (N, p, n)
        Measurement Jacobian (shared or per run).
    R : ndarray, shape (p, p)
        Measurement-noise covariance.
    z : ndarray, shape (N, p)
        Measurements.
    hx : ndarray, shape (N, p), optional
        Predicted measurements ``h(x)``; ``x H^T`` when omitted (a linear measurement).

    Returns
    -------
    x, P : ndarray
        Posterior states (N, n) and covariances (N, n, n), Joseph form.

    Examples
    --------
    >>> import numpy as np
    >>> x, P = ekf_update(np.zeros((1, 2)), np.eye(2)[None], np.array([[1.0, 0.0]]),
    ...                   np.eye(1), np.array([[2.0]]))
    >>> x.tolist(), np.diag(P[0]).tolist()
    ([[1.0, 0.0]], [0.5, 1.0])
    """
    n = x.shape[1]
    PHT = P @ _T(H)
    S = H @ PHT + R
    SI = _inv(S)
    K = PHT @ SI
    if hx is None:
        hx = (H @ x[:, :, None])[:, :, 0] if H.ndim == 3 else x @ H.T
    y = z - hx
    x = x + np.einsum("nij,nj->ni", K, y)
    I_KH = np.eye(n) - K @ H
    P = (I_KH @ P) @ _T(I_KH) + (K @ R) @ _T(K)
    return x, P


def ekf_predict(x_prior, P, F, Q):
    """Covariance prediction of N extended Kalman filters (filterpy's ``predict``).

    Parameters
    ----------
    x_prior : ndarray, shape (N, n)
        The predicted states ``f(x, u)`` (``F x + B u`` on a linear model), computed by
        the caller: filterpy's ``predict_x``.
    P : ndarray, shape (N, n, n)
        Posterior covariances.
    F : ndarray, shape (n, n) or (N, n, n)
        Transition Jacobian at the posterior state.
    Q : ndarray, shape (n, n)
        Process-noise covariance.

    Returns
    -------
    x, P : ndarray
        ``x_prior`` and ``F P F^T + Q``.

    Examples
    --------
    >>> import numpy as np
    >>> _, P = ekf_predict(np.zeros((1, 1)), np.ones((1, 1, 1)), 2 * np.eye(1), np.eye(1))
    >>> P.tolist()
    [[[5.0]]]
    """
    return x_prior, (F @ P) @ _T(F) + Q


def merwe_weights(n, alpha, beta, kappa):
    """Weights of Van der Merwe's scaled sigma points (filterpy's ``_compute_weights``).

    Parameters
    ----------
    n : int
        State dimension.
    alpha, beta, kappa : float
        Spread, prior-knowledge and secondary scaling parameters.

    Returns
    -------
    Wm, Wc : ndarray, shape (2 n + 1,)
        Weights of the mean and of the covariance.

    Examples
    --------
    >>> Wm, Wc = merwe_weights(2, 1.0, 2.0, 0.0)
    >>> Wm.tolist(), Wc.tolist()
    ([0.0, 0.25, 0.25, 0.25, 0.25], [2.0, 0.25, 0.25, 0.25, 0.25])
    """
    if isinstance(n, bool) or not isinstance(n, numbers.Integral) or n < 1:
        raise ValueError(f"n must be a state dimension, an int >= 1; found {n!r}")
    for name, value in (("alpha", alpha), ("beta", beta), ("kappa", kappa)):
        if isinstance(value, bool) or not isinstance(value, numbers.Real) \
                or not math.isfinite(value):
            raise ValueError(f"{name} must be a finite real number; found {value!r}")
    if not alpha ** 2 * (n + kappa) > 0:
        raise ValueError(f"alpha and kappa must make the sigma-point spread "
                         f"alpha^2 (n + kappa) positive; found alpha={alpha!r}, "
                         f"kappa={kappa!r}, n={n}")
    lambda_ = alpha ** 2 * (n + kappa) - n
    c = .5 / (n + lambda_)
    Wc = np.full(2 * n + 1, c)
    Wm = np.full(2 * n + 1, c)
    Wc[0] = lambda_ / (n + lambda_) + (1 - alpha ** 2 + beta)
    Wm[0] = lambda_ / (n + lambda_)
    return Wm, Wc


def sigma_points(x, P, alpha, kappa):
    """Van der Merwe's scaled sigma points of N Gaussians (filterpy's ``sigma_points``).

    Parameters
    ----------
    x : ndarray, shape (N, n)
        Means.
    P : ndarray, shape (N, n, n)
        Covariances (symmetric positive definite).
    alpha, kappa : float
        As for :func:`merwe_weights`.

    Returns
    -------
    ndarray, shape (N, 2 n + 1, n)
        Point 0 is the mean, points 1..n are ``x + U_k``, points n+1..2n ``x - U_k``,
        ``U_k`` the k-th row of the upper Cholesky factor of ``(n + lambda) P``.

    Raises
    ------
    numpy.linalg.LinAlgError
        If some ``P`` is not positive definite.

    Examples
    --------
    >>> import numpy as np
    >>> sigma_points(np.zeros((1, 1)), 4 * np.ones((1, 1, 1)), 1.0, 0.0)[0, :, 0].tolist()
    [0.0, 2.0, -2.0]
    """
    N, n = x.shape
    lambda_ = alpha ** 2 * (n + kappa) - n
    # scipy.linalg.cholesky's upper factor U (U^T U = A) is the transposed lower factor
    U = _T(np.linalg.cholesky((lambda_ + n) * P))
    sig = np.empty((N, 2 * n + 1, n))
    sig[:, 0] = x
    sig[:, 1:n + 1] = x[:, None, :] + U
    sig[:, n + 1:] = x[:, None, :] - U
    return sig


def unscented_transform(sigmas, Wm, Wc, noise_cov=None):
    """Mean and covariance of N sets of weighted points (filterpy's ``unscented_transform``).

    Parameters
    ----------
    sigmas : ndarray, shape (N, 2 n + 1, m)
        Transformed sigma points.
    Wm, Wc : ndarray, shape (2 n + 1,)
        Weights.
    noise_cov : ndarray, shape (m, m), optional
        Added to the covariance.

    Returns
    -------
    x : ndarray, shape (N, m)
    P : ndarray, shape (N, m, m)

    Examples
    --------
    >>> import numpy as np
    >>> Wm, Wc = merwe_weights(1, 1.0, 2.0, 0.0)
    >>> x, P = unscented_transform(np.array([[[0.0], [1.0], [-1.0]]]), Wm, Wc)
    >>> x.tolist(), P.tolist()
    ([[0.0]], [[[1.0]]])
    """
    x = np.einsum("k,nkm->nm", Wm, sigmas)
    y = sigmas - x[:, None, :]
    P = _T(y * Wc[None, :, None]) @ y
    if noise_cov is not None:
        P = P + noise_cov
    return x, P


def ukf_predict(sigmas_f, Wm, Wc, Q, alpha, kappa):
    """Prior of N unscented Kalman filters from their propagated sigma points.

    filterpy's ``UnscentedKalmanFilter.predict`` after ``compute_process_sigmas``:
    the unscented transform of ``sigmas_f = f(sigma_points(x, P))`` plus Q, then the
    sigma points of the prior, which ``update`` uses.

    Parameters
    ----------
    sigmas_f : ndarray, shape (N, 2 n + 1, n)
        The transition applied to the sigma points of the posterior.
    Wm, Wc : ndarray
        Weights (:func:`merwe_weights`).
    Q : ndarray, shape (n, n)
    alpha, kappa : float

    Returns
    -------
    x, P, sigmas : ndarray
        Prior means (N, n), covariances (N, n, n) and their sigma points.

    Examples
    --------
    >>> import numpy as np
    >>> Wm, Wc = merwe_weights(1, 1.0, 2.0, 0.0)
    >>> sig = sigma_points(np.zeros((1, 1)), np.ones((1, 1, 1)), 1.0, 0.0)
    >>> x, P, sig = ukf_predict(2 * sig, Wm, Wc, np.eye(1), 1.0, 0.0)   # f(x) = 2 x
    >>> P.tolist(), sig[0, :, 0].tolist()
    ([[[5.0]]], [0.0, 2.23606797749979, -2.23606797749979])
    """
    x, P = unscented_transform(sigmas_f, Wm, Wc, Q)
    return x, P, sigma_points(x, P, alpha, kappa)


def ukf_update(x, P, sigmas_f, sigmas_h, Wm, Wc, R, z):
    """Measurement update of N unscented Kalman filters (filterpy's ``update``).

    Parameters
    ----------
    x, P : ndarray
        Prior means and covariances, shapes (N, n) and (N, n, n).
    sigmas_f : ndarray, shape (N, 2 n + 1, n)
        Sigma points of the prior (:func:`ukf_predict`).
    sigmas_h : ndarray, shape (N, 2 n + 1, p)
        The measurement function applied to them.
    Wm, Wc : ndarray
    R : ndarray, shape (p, p)
    z : ndarray, shape (N, p)

    Returns
    -------
    x, P : ndarray
        Posterior means and covariances ``P - K S K^T``.

    Examples
    --------
    >>> import numpy as np
    >>> Wm, Wc = merwe_weights(1, 1.0, 2.0, 0.0)
    >>> x, P = np.zeros((1, 1)), np.ones((1, 1, 1))
    >>> sig = sigma_points(x, P, 1.0, 0.0)
    >>> x, P = ukf_update(x, P, sig, sig, Wm, Wc, np.eye(1), np.array([[1.0]]))
    >>> x.tolist(), P.tolist()
    ([[0.5]], [[[0.5]]])
    """
    zp, S = unscented_transform(sigmas_h, Wm, Wc, R)
    SI = _inv(S)
    dx = sigmas_f - x[:, None, :]
    dz = sigmas_h - zp[:, None, :]
    Pxz = _T(dx * Wc[None, :, None]) @ dz
    K = Pxz @ SI
    y = z - zp
    x = x + np.einsum("nij,nj->ni", K, y)
    P = P - K @ (S @ _T(K))
    return x, P


class BatchKalmanState:
    """State of N filters in lock-step (``engine="batched"``).

    Attributes
    ----------
    x : ndarray, shape (N, n+q)
        Prior before :meth:`~FaultEKF.batch_correct`, posterior after it.
    P : ndarray, shape (N, n+q, n+q)
        Their covariances.
    sigmas : ndarray, shape (N, 2(n+q)+1, n+q) or None
        UKF: the sigma points of the prior (filterpy's ``sigmas_f``).
    live : ndarray of bool, shape (N,)
        False for a run frozen after a non-finite measurement.

    Examples
    --------
    >>> import numpy as np
    >>> st = BatchKalmanState(np.zeros((3, 2)), np.ones((3, 2, 2)))
    >>> st.live.tolist()
    [True, True, True]
    """

    __slots__ = ("x", "P", "sigmas", "live")

    def __init__(self, x, P, sigmas=None):
        self.x, self.P, self.sigmas = x, P, sigmas
        self.live = np.ones(x.shape[0], bool)

    def __len__(self):
        """The number of runs N."""
        return self.x.shape[0]


_EVERY = {}  # N -> arange(N), read-only: the rows of a batch whose runs are all live


def row_index(rows, N):
    """The rows of :func:`live_rows` as an index array (for the compiled kernels)."""
    if not isinstance(rows, slice):
        return rows
    idx = _EVERY.get(N)
    if idx is None:
        idx = _EVERY[N] = np.arange(N)
        idx.setflags(write=False)
    return idx


def live_rows(live):
    """Index of the live runs: a full slice, an index array, or None (none live)."""
    if live.all():
        return slice(None)
    idx = np.flatnonzero(live)
    return idx if idx.size else None
