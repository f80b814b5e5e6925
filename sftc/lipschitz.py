"""Estimate the (structured) Lipschitz constant zeta of a nonlinearity over a box.

Theorem 2 needs a constant zeta with :math:`\\|\\psi(x, u) - \\psi(x', u)\\| \\le
\\zeta\\|H_\\phi(x - x')\\|` where :math:`\\phi = G_\\phi\\psi` (the structured form of
(38), :doc:`/theory_lipschitz`; :math:`G_\\phi = H_\\phi = I` is the paper's (38)). On a
convex box the mean value theorem gives

.. math::

    \\zeta = \\sup_{x \\in \\text{box}} \\|K(x)\\|_2, \\qquad
    G_\\phi^+ \\frac{\\partial\\phi}{\\partial x}(x) = K(x) H_\\phi,

so :func:`lipschitz_bound` maximises :math:`\\|G_\\phi^+ J_\\phi(x) H_\\phi^+\\|_2` over the
box, by sampling and then a local (bounded Powell) maximisation from the best samples.
The result is an *estimate*: the largest value found, hence a lower bound of the true
constant, never a proof. Use it to choose ``lipschitz=`` with a safety factor, or with an
analytic bound where one is available.
"""

from typing import NamedTuple

import numpy as np

from ._validate import as_matrix, as_vector

__all__ = ["lipschitz_bound", "LipschitzEstimate"]


class LipschitzEstimate(NamedTuple):
    """Result of :func:`lipschitz_bound` (unpacks as ``value, x, u, ...``).

    Attributes
    ----------
    value : float
        Largest structured Jacobian norm found (a lower bound of zeta).
    x : ndarray
        State where it was found.
    u : ndarray or None
        Input where it was found (None when ``u`` was None).
    evaluations : int
        Number of Jacobian evaluations spent.
    leak : float
        Largest relative part of the Jacobian outside the structure (columns of
        ``J_phi`` outside range(G_phi), rows of ``G_phi^+ J_phi`` outside the row space
        of ``H_phi``); near zero when the structure fits.

    Examples
    --------
    >>> est = LipschitzEstimate(0.5, [0.0], None, 10, 0.0)
    >>> value, x, *_ = est
    >>> value
    0.5
    """

    value: float
    x: np.ndarray
    u: object
    evaluations: int
    leak: float


def _jacobian(fun, x, n_out, rel_step):
    """Central finite-difference Jacobian of ``fun`` at ``x`` (n_out x len(x))."""
    J = np.empty((n_out, x.size))
    for j in range(x.size):
        h = rel_step * max(1.0, abs(x[j]))
        xp, xm = x.copy(), x.copy()
        xp[j] += h
        xm[j] -= h
        J[:, j] = (fun(xp) - fun(xm)) / (2 * h)
    return J


def _input_box(u):
    """``u`` of :func:`lipschitz_bound` checked: (u, None) for a fixed input vector (or
    None), (box, box) for a 2 x m box ``[u_lower, u_upper]``."""
    if u is None:
        return None, None
    ua = np.asarray(u, dtype=float)
    if ua.ndim != 2:
        return as_vector("u", ua), None
    if ua.shape[0] != 2:
        raise ValueError("u must be a vector or a 2 x m box [u_lower, u_upper]; "
                         f"found shape {ua.shape}")
    if not np.all(ua[0] <= ua[1]) or not np.all(np.isfinite(ua)):
        raise ValueError(f"u box must have finite u[0] <= u[1]; found {ua.tolist()}")
    return ua, ua


def lipschitz_bound(phi, lower, upper, *, u=None, G_phi=None, H_phi=None, samples=256,
                    starts=4, seed=None, jacobian=None, rel_step=1e-6, leak_tol=1e-6):
    """Estimate the structured Lipschitz constant zeta of ``phi`` over a box.

    Parameters
    ----------
    phi : callable
        ``phi(x, u) -> R^n`` (the discrete-time term of (37), e.g. ``Ts * g(x, u)``).
    lower, upper : array_like
        Corners of the box of states, length n each, ``lower < upper``.
    u : array_like, optional
        Input: a fixed vector (length m), or a 2 x m array ``[u_lower, u_upper]``: a box
        of inputs over which the constant must hold uniformly. ``None`` calls
        ``phi(x, None)``.
    G_phi : array_like, optional
        n x k: ``phi = G_phi psi`` (default ``I_n``).
    H_phi : array_like, optional
        l x n: ``psi`` depends on ``x`` through ``H_phi x`` (default ``I_n``).
    samples : int
        Number of uniformly drawn points (default 256).
    starts : int
        Number of best samples refined by a local maximisation (default 4; 0: none).
    seed : int or numpy.random.Generator, optional
        Makes the sampling reproducible.
    jacobian : callable, optional
        ``jacobian(x, u) -> n x n`` array, the analytic Jacobian of phi in x (default
        central finite differences with relative step ``rel_step``).
    leak_tol : float
        Largest relative part of the Jacobian allowed outside the structure.

    Returns
    -------
    LipschitzEstimate
        ``(value, x, u, evaluations, leak)``.

    Raises
    ------
    ValueError
        Bad box or shapes; or the Jacobian has a part outside the structure (phi's
        variations leave range(G_phi), or psi varies in a direction H_phi does not see):
        no finite structured constant exists.

    See Also
    --------
    design_uio : Theorem 2 with lipschitz=.

    Notes
    -----
    The value is the largest :math:`\\|G_\\phi^+ J_\\phi(x, u) H_\\phi^+\\|_2` found, a
    lower bound of the true zeta (the supremum over the box). Sampling and local search
    can miss a narrow peak; the estimate is exact for functions whose Jacobian norm peaks
    at a sampled point, a box corner, or a smooth interior maximum.

    Examples
    --------
    A pendulum term ``Ts * a * sin(x0)`` entering the second row only: structured with
    ``G = e2``, ``H = e1`` its constant is ``Ts * a``, found at ``x0 = 0``:

    >>> import numpy as np, sftc
    >>> phi = lambda x, u: np.array([0.0, 1e-3 * 9.8 * np.sin(x[0])])
    >>> est = sftc.lipschitz_bound(phi, [-1.0, -1.0], [1.0, 1.0], G_phi=[[0.0], [1.0]],
    ...                            H_phi=[[1.0, 0.0]], seed=0)
    >>> round(est.value, 6), round(float(est.x[0]), 3)
    (0.0098, 0.0)
    """
    if not callable(phi):
        raise TypeError(f"phi must be callable phi(x, u) -> R^n; found {type(phi).__name__}")
    lower = as_vector("lower", lower)
    n = lower.size
    upper = as_vector("upper", upper, n)
    if not np.all(lower < upper):
        i = int(np.argmax(~(lower < upper)))
        raise ValueError(f"lower must be below upper in every entry; found lower[{i}] = "
                         f"{lower[i]} >= upper[{i}] = {upper[i]}")
    for name, val, lo in (("samples", samples, 1), ("starts", starts, 0)):
        if isinstance(val, bool) or not isinstance(val, (int, np.integer)) or val < lo:
            raise ValueError(f"{name} must be an integer >= {lo}; found {val!r}")
    u, u_box = _input_box(u)
    G = np.eye(n) if G_phi is None else as_matrix("G_phi", G_phi, (n, None))
    Hx = np.eye(n) if H_phi is None else as_matrix("H_phi", H_phi, (None, n))
    Gp, Hp = np.linalg.pinv(G), np.linalg.pinv(Hx)
    PG = G @ Gp                      # projector on range(G)
    PH = Hp @ Hx                     # projector on the row space of Hx
    rng = np.random.default_rng(seed)
    mu = u_box.shape[1] if u_box is not None else 0

    def phi_x(x, uu):
        val = np.asarray(phi(x, uu), dtype=float).ravel()
        if val.size != n:
            raise ValueError(f"phi(x, u) must return a vector of length {n}; "
                             f"found {val.size} values")
        if not np.all(np.isfinite(val)):
            raise ValueError(f"phi(x, u) returned non-finite values at x={x}, u={uu}")
        return val

    def jac(x, uu):
        if jacobian is not None:
            return as_matrix("jacobian(x, u)", jacobian(x, uu), (n, n))
        return _jacobian(lambda xx: phi_x(xx, uu), x, n, rel_step)

    state = {"evals": 0, "leak": 0.0, "where": None}

    def norm_at(w):
        x = np.clip(w[:n], lower, upper)
        uu = np.clip(w[n:], u_box[0], u_box[1]) if u_box is not None else u
        J = jac(x, uu)
        state["evals"] += 1
        K = Gp @ J
        scale = np.linalg.norm(J, 2)
        if scale > 0:
            leak = max(np.linalg.norm(J - PG @ J, 2), np.linalg.norm(K - K @ PH, 2)) / scale
            if leak > state["leak"]:
                state["leak"], state["where"] = leak, x
        return float(np.linalg.norm(K @ Hp, 2))

    lo_all = np.concatenate([lower, u_box[0] if u_box is not None else []])
    hi_all = np.concatenate([upper, u_box[1] if u_box is not None else []])
    W = lo_all + (hi_all - lo_all) * rng.random((samples, n + mu))
    # the centre of the box is a cheap, likely maximiser (smooth even functions)
    W[0] = (lo_all + hi_all) / 2
    vals = np.array([norm_at(w) for w in W])
    order = np.argsort(vals)[::-1]
    best_w, best = W[order[0]].copy(), float(vals[order[0]])
    if starts:
        from scipy.optimize import minimize

        fixed = hi_all == lo_all
        for k in order[:starts]:
            res = minimize(lambda w: -norm_at(w), W[k], method="Powell",
                           bounds=list(zip(lo_all, hi_all)),
                           options={"maxfev": 200 * (n + mu), "xtol": 1e-8, "ftol": 1e-12})
            if np.isfinite(res.fun) and -res.fun > best:
                best, best_w = float(-res.fun), np.where(fixed, lo_all, res.x)
    if state["leak"] > leak_tol:
        raise ValueError(
            "phi's Jacobian leaves the structure (G_phi, H_phi) by a relative "
            f"{state['leak']:.3g} at x={np.round(state['where'], 6).tolist()}: phi's "
            "variations must lie in range(G_phi) and psi = pinv(G_phi) phi must depend on x "
            "only through H_phi x; no finite structured constant exists for this structure")
    x_best = np.clip(best_w[:n], lower, upper)
    u_best = (np.clip(best_w[n:], u_box[0], u_box[1]) if u_box is not None
              else (None if u is None else u.copy()))
    return LipschitzEstimate(best, x_best, u_best, state["evals"], float(state["leak"]))


def check_structure(aug, lipschitz, G_phi, H_phi):
    """Validate the structure ``(G_phi, H_phi)`` of Theorem 2's nonlinearity.

    Returns the two matrices (n x m and l x n), or None for a default identity.

    Examples
    --------
    >>> import control as ct, sftc
    >>> aug = sftc.augment(ct.ss([[0.9, 0.1], [0, 0.5]], [[0], [1]], [[1, 0], [1, 0]], 0,
    ...                          dt=1), Fs=[[1], [0]])
    >>> G, Hx = check_structure(aug, 0.1, [[0], [1]], [[1, 0]])
    >>> G.shape, Hx.shape
    ((2, 1), (1, 2))
    >>> check_structure(aug, 0.1, [[0, 1]], None)
    Traceback (most recent call last):
    ...
    ValueError: G_phi has the wrong shape: expected 2 x any, found 1 x 2
    """
    n = aug.nplant
    if lipschitz is None:
        for name, val in (("G_phi", G_phi), ("H_phi", H_phi)):
            if val is not None:
                raise ValueError(f"{name} was given without lipschitz: the structure of "
                                 "phi = G_phi psi belongs to Theorem 2; found lipschitz=None")
        return None, None
    G = None if G_phi is None else as_matrix("G_phi", G_phi, (n, None))
    Hx = None if H_phi is None else as_matrix("H_phi", H_phi, (None, n))
    return G, Hx


def range_check(phi, G_phi, aug, npoints=8, tol=1e-8):
    """Check that phi's variations lie in range(G_phi) on test points; return a note.

    The test points are the origin and ``npoints`` standard-normal states (seed 0), with
    a zero input. Only the differences ``phi(x_i, 0) - phi(0, 0)`` matter to Theorem 2
    (a constant offset outside range(G_phi) is harmless). A
    :class:`~sftc.CertificateWarning` says when they leave range(G_phi): the certificate
    then does not cover phi.

    Examples
    --------
    >>> import warnings, numpy as np, control as ct, sftc
    >>> aug = sftc.augment(ct.ss([[0.9, 0.1], [0, 0.5]], [[0], [1]], [[1, 0], [1, 0]], 0,
    ...                          dt=1), Fs=[[1], [0]])
    >>> range_check(lambda x, u: [0.0, np.sin(x[0])], np.array([[0.0], [1.0]]), aug)[:46]
    "phi's variations lie in range(G_phi) at 8 test"
    >>> with warnings.catch_warnings(record=True) as w:
    ...     warnings.simplefilter("always")
    ...     note = range_check(lambda x, u: np.sin(x), np.array([[0.0], [1.0]]), aug)
    >>> w[0].category is sftc.CertificateWarning, note[:30]
    (True, "phi's variations do NOT lie in")
    """
    import warnings

    from .exceptions import CertificateWarning

    n = aug.nplant
    u0 = np.zeros(aug.ninputs)
    X = np.vstack([np.zeros(n), np.random.default_rng(0).standard_normal((npoints, n))])
    try:
        vals = np.array([np.asarray(phi(x, u0), dtype=float).reshape(n) for x in X])
    except Exception as exc:  # user code: report, do not hide the design
        note = (f"phi could not be evaluated at the test points ({type(exc).__name__}: "
                f"{exc}); range(G_phi) was not checked")
        warnings.warn(note, CertificateWarning, stacklevel=3)
        return note
    D = vals[1:] - vals[0]
    Pperp = np.eye(n) - G_phi @ np.linalg.pinv(G_phi)
    scale = np.maximum(np.linalg.norm(D, axis=1), 1e-300)
    rel = np.linalg.norm(D @ Pperp.T, axis=1) / scale
    worst = float(rel.max()) if np.any(np.linalg.norm(D, axis=1) > 0) else 0.0
    if worst > tol:
        i = int(np.argmax(rel))
        note = (f"phi's variations do NOT lie in range(G_phi): at the test point "
                f"x={np.round(X[i + 1], 4).tolist()} a relative {worst:.3g} of "
                "phi(x, 0) - phi(0, 0) is outside it, so the certificate does not cover "
                "phi; enlarge G_phi")
        warnings.warn(note, CertificateWarning, stacklevel=3)
        return note
    return (f"phi's variations lie in range(G_phi) at {npoints} test points (largest "
            f"relative residual {worst:.2g})")
