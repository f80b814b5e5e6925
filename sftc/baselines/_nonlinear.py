"""The user's nonlinearity ``phi(x, u)`` of the Kalman baselines, one run or many at once.

:class:`Nonlinearity` checks what ``phi`` returns and evaluates it for the M states of a
batch (the runs of a campaign, or their sigma points) either in one call, with the
states as columns (``x`` (n, M), ``u`` (m, M) -> (n, M), python-control's convention for
the functions of a ``NonlinearIOSystem``, as :class:`sftc.plants.base.NonlinearPlant`),
or in a loop of one call per state. ``vectorized=None`` (default) decides on the first
batch of more than one state: the batched call is used from then on when it returns the
per-state results to 1e-12 relative (elementwise numpy functions give them to a few
ulps), the loop otherwise (a function that raises on 2-D input, or returns the wrong
shape or other numbers, such as ``np.linalg.norm(x)``). The decision is in
:attr:`Nonlinearity.vectorized`.

:func:`numeric_jacobian` (one state) and :meth:`Nonlinearity.jacobian_rows` (M states,
all 2 n M perturbed states in one batched evaluation) are the central differences the
EKF uses when no Jacobian is given; with the loop they give the same numbers.
"""

import numpy as np

from .._validate import nonlinearity_value

__all__ = ["Nonlinearity", "numeric_jacobian", "VECTORIZED"]

#: accepted values of ``vectorized``
VECTORIZED = (None, True, False)

#: relative agreement the batched call must reach on the first batch (as NonlinearPlant)
_RTOL = 1e-12


def numeric_jacobian(f, x, u, h=1e-6):
    """Central-difference Jacobian of ``f(x, u)`` in x, step ``h (1 + |x_i|)``.

    Examples
    --------
    >>> import numpy as np
    >>> J = numeric_jacobian(lambda x, u: np.array([x[0] * x[1], x[1]]), np.array([2.0, 3.0]),
    ...                      np.zeros(0))
    >>> np.round(J, 6).tolist()
    [[3.0, 2.0], [0.0, 1.0]]
    """
    n = x.shape[0]
    J = np.empty((n, n))
    for i in range(n):
        step = h * (1.0 + abs(x[i]))
        xp, xm = x.copy(), x.copy()
        xp[i] += step
        xm[i] -= step
        J[:, i] = (np.asarray(f(xp, u), float) - np.asarray(f(xm, u), float)) / (2 * step)
    return J


class Nonlinearity:
    """``phi(x, u) -> R^n``, checked, for one state or a batch (module docstring).

    Parameters
    ----------
    fcn : callable
        ``phi(x, u)``: x of length n, u of length m; optionally x (n, M), u (m, M) ->
        (n, M).
    n : int
        Length of x and of phi.
    vectorized : {None, True, False}
        True: one call per batch (an error if the call does not return (n, M));
        False: one call per state; None: decided on the first batch of two or more
        states.

    Examples
    --------
    >>> import numpy as np
    >>> phi = Nonlinearity(lambda x, u: 0.1 * np.sin(x), 2)
    >>> phi.rows(np.ones((3, 2)), np.zeros((3, 1))).shape, phi.vectorized
    ((3, 2), True)
    >>> norm = Nonlinearity(lambda x, u: np.linalg.norm(x) * np.ones(2), 2)
    >>> norm.rows(np.ones((3, 2)), np.zeros((3, 1)))[0].round(6).tolist(), norm.vectorized
    ([1.414214, 1.414214], False)
    """

    def __init__(self, fcn, n, vectorized=None):
        if not callable(fcn):
            raise TypeError("nonlinearity must be callable phi(x, u) -> R^n; "
                            f"found {type(fcn).__name__}")
        if vectorized not in VECTORIZED:
            raise ValueError(f"vectorized must be None, True or False; found {vectorized!r}")
        self.fcn, self.n, self.vectorized = fcn, int(n), vectorized

    def __call__(self, x, u):
        """phi at one state, checked: a finite vector of length n."""
        return nonlinearity_value(self.fcn(x, u), self.n, x, u)

    def rows(self, X, U):
        """phi at M states: X (M, n), U (M, m) -> (M, n), in one call or a loop."""
        M, n = X.shape[0], self.n
        vec = self.vectorized
        loop = None
        if vec is not True:
            loop = np.empty((M, n))
            for i in range(M):
                loop[i] = self(X[i], U[i])
            if vec is False or M == 1:
                return loop
        try:
            with np.errstate(all="ignore"):
                out = np.asarray(self.fcn(X.T, U.T), float)
            batch = out.T if out.shape == (n, M) else None
        except Exception:
            if vec:
                raise
            out, batch = None, None
        if vec is None:
            ok = batch is not None and np.allclose(batch, loop, rtol=_RTOL, atol=0)
            self.vectorized = bool(ok)
            return batch if ok else loop
        if batch is None:
            raise ValueError(f"vectorized=True: nonlinearity(x (n, M), u (m, M)) must "
                             f"return shape ({n}, {M}); found {out.shape}")
        if not np.all(np.isfinite(batch)):
            bad = int(np.flatnonzero(~np.all(np.isfinite(batch), axis=1))[0])
            raise ValueError(f"nonlinearity(x, u) returned non-finite values at "
                             f"x={X[bad]}")
        return batch

    def jacobian_rows(self, X, U, h=1e-6):
        """Central differences of phi at M states (M, n, n), as :func:`numeric_jacobian`
        of each, with the 2 n M perturbed states in one :meth:`rows` call."""
        M, n = X.shape
        step = h * (1.0 + np.abs(X))                      # (M, n): step of state i
        Xp = np.repeat(X[:, None, :], n, axis=1)          # (M, n perturbed, n)
        Xm = Xp.copy()
        idx = np.arange(n)
        Xp[:, idx, idx] += step
        Xm[:, idx, idx] -= step
        Ur = np.repeat(U, n, axis=0)
        f = self.rows(np.concatenate([Xp.reshape(M * n, n), Xm.reshape(M * n, n)]),
                      np.concatenate([Ur, Ur]))
        fp, fm = f[:M * n].reshape(M, n, n), f[M * n:].reshape(M, n, n)  # [m, i]: at x +- s e_i
        return np.swapaxes((fp - fm) / (2 * step)[:, :, None], 1, 2)
