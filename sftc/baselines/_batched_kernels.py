"""Compiled loops of the batched EKF and UKF (numba, the optional ``fast`` extra).

The same equations as :func:`sftc.baselines.batched.ekf_update` and
:func:`~sftc.baselines.batched.ekf_predict` (filterpy's), and as
:func:`~sftc.baselines.batched.sigma_points`, :func:`~sftc.baselines.batched.ukf_predict`
and :func:`~sftc.baselines.batched.ukf_update`, one run after the other, in place,
without the temporaries of the stacked numpy products (a UKF step of a 10-run batch
was some 40 numpy calls). The inverse of the innovation covariance is Gauss-Jordan
elimination with partial pivoting (LAPACK's ``getri`` in numpy and filterpy: the same
matrix to rounding); the sigma points' factor is the Cholesky-Banachiewicz recursion on
the lower triangle (LAPACK's ``potrf``, the same factor to rounding). Used by
:class:`sftc.baselines.FaultEKF` and :class:`~sftc.baselines.FaultUKF` when numba is
installed; the numpy functions are the reference (the tests run both against
filterpy's objects). A campaign's batches (:data:`SPECIALIZE_ROWS` runs or more) get the
kernels compiled for their dimensions (:func:`get`), which give the same bits.
"""

import math

import numpy as np

from .. import _kernels

_COMPILED = {}


def _invert(S, A):
    """A[:, p:] = S^-1 (p x p) by Gauss-Jordan with partial pivoting on [S | I]."""
    p = S.shape[0]
    for c in range(p):
        for d in range(p):
            A[c, d] = S[c, d]
            A[c, p + d] = 1.0 if c == d else 0.0
    for c in range(p):
        piv = c
        for e in range(c + 1, p):
            if abs(A[e, c]) > abs(A[piv, c]):
                piv = e
        if piv != c:
            for d in range(2 * p):
                A[c, d], A[piv, d] = A[piv, d], A[c, d]
        inv = 1.0 / A[c, c]
        for d in range(2 * p):
            A[c, d] *= inv
        for e in range(p):
            if e != c:
                f = A[e, c]
                if f != 0.0:
                    for d in range(2 * p):
                        A[e, d] -= f * A[c, d]


def _ekf_update(x, P, H, R, z, rows, out):
    n = x.shape[1]
    p = H.shape[0]
    PHT = np.empty((n, p))
    S = np.empty((p, p))
    A = np.empty((p, 2 * p))
    K = np.empty((n, p))
    IKH = np.empty((n, n))
    T1 = np.empty((n, n))
    KR = np.empty((n, p))
    for r in range(rows.shape[0]):
        i = rows[r]
        # PHT = P H^T, S = H PHT + R
        for a in range(n):
            for c in range(p):
                acc = 0.0
                for b in range(n):
                    acc += P[i, a, b] * H[c, b]
                PHT[a, c] = acc
        for c in range(p):
            for d in range(p):
                acc = 0.0
                for b in range(n):
                    acc += H[c, b] * PHT[b, d]
                S[c, d] = acc + R[c, d]
        _invert(S, A)
        # K = PHT SI; x += K (z - H x)
        for a in range(n):
            for c in range(p):
                acc = 0.0
                for d in range(p):
                    acc += PHT[a, d] * A[d, p + c]
                K[a, c] = acc
        for c in range(p):
            acc = 0.0
            for b in range(n):
                acc += H[c, b] * x[i, b]
            S[c, 0] = z[r, c] - acc  # the innovation (S is free now)
        for a in range(n):
            acc = 0.0
            for c in range(p):
                acc += K[a, c] * S[c, 0]
            x[i, a] += acc
        # Joseph form: P = (I - K H) P (I - K H)^T + K R K^T
        for a in range(n):
            for b in range(n):
                acc = 0.0
                for c in range(p):
                    acc += K[a, c] * H[c, b]
                IKH[a, b] = (1.0 if a == b else 0.0) - acc
        for a in range(n):
            for b in range(n):
                acc = 0.0
                for e in range(n):
                    acc += IKH[a, e] * P[i, e, b]
                T1[a, b] = acc
        for a in range(n):
            for c in range(p):
                acc = 0.0
                for d in range(p):
                    acc += K[a, d] * R[d, c]
                KR[a, c] = acc
        for a in range(n):
            for b in range(n):
                acc = 0.0
                for e in range(n):
                    acc += T1[a, e] * IKH[b, e]
                acc2 = 0.0
                for c in range(p):
                    acc2 += KR[a, c] * K[b, c]
                P[i, a, b] = acc + acc2
        for a in range(n):
            out[i, a] = x[i, a]


def _ekf_predict(x, P, xp, F, Q, rows):
    n = x.shape[1]
    shared = F.shape[0] == 1
    T1 = np.empty((n, n))
    for r in range(rows.shape[0]):
        i = rows[r]
        f = 0 if shared else r
        for a in range(n):
            x[i, a] = xp[r, a]
        for a in range(n):
            for b in range(n):
                acc = 0.0
                for e in range(n):
                    acc += F[f, a, e] * P[i, e, b]
                T1[a, b] = acc
        for a in range(n):
            for b in range(n):
                acc = 0.0
                for e in range(n):
                    acc += T1[a, e] * F[f, b, e]
                P[i, a, b] = acc + Q[a, b]


def _points(x, P, i, c, sig, r, L):
    """sig[r] = the 2 n + 1 sigma points of (x[i], P[i]) (batched.sigma_points): x,
    x + U_k, x - U_k with U_k row k of the upper factor U = L^T of c P[i], L (n, n)
    the lower Cholesky factor of its lower triangle. False if c P[i] is not positive
    definite (then sig[r] is incomplete)."""
    n = x.shape[1]
    for j in range(n):
        s = c * P[i, j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if not s > 0.0:  # also NaN
            return False
        d = math.sqrt(s)
        L[j, j] = d
        for a in range(j + 1, n):
            t = c * P[i, a, j]
            for k in range(j):
                t -= L[a, k] * L[j, k]
            L[a, j] = t / d
    for a in range(n):
        sig[r, 0, a] = x[i, a]
    for k in range(n):
        for a in range(n):
            u = L[a, k] if a >= k else 0.0
            sig[r, 1 + k, a] = x[i, a] + u
            sig[r, n + 1 + k, a] = x[i, a] - u
    return True


def _ukf_sigmas(x, P, rows, c, sig):
    """sig[r] = sigma points of run rows[r]; False if some c P is not positive definite."""
    n = x.shape[1]
    L = np.empty((n, n))
    for r in range(rows.shape[0]):
        if not _points(x, P, rows[r], c, sig, r, L):
            return False
    return True


def _ukf_prior(sf, Wm, Wc, Q, c, rows, x, P, sigmas):
    """batched.ukf_predict in place: x[i], P[i] = the unscented transform of sf[r] plus
    Q, sigmas[i] = their sigma points (i = rows[r]); False if not positive definite."""
    K = sf.shape[1]
    n = sf.shape[2]
    L = np.empty((n, n))
    y = np.empty((K, n))
    for r in range(rows.shape[0]):
        i = rows[r]
        # the sums over the points k run in the order k = 0..K-1 from 0.0, each in its
        # own accumulator: the loops over k outermost (independent additions, not one
        # chain of K per entry) round exactly as one sum per entry would
        for a in range(n):
            x[i, a] = 0.0
        for k in range(K):
            for a in range(n):
                x[i, a] += Wm[k] * sf[r, k, a]
        for k in range(K):
            for a in range(n):
                y[k, a] = sf[r, k, a] - x[i, a]
        for a in range(n):
            for b in range(n):
                P[i, a, b] = 0.0
        for k in range(K):
            for a in range(n):
                w = y[k, a] * Wc[k]
                for b in range(n):
                    P[i, a, b] += w * y[k, b]
        for a in range(n):
            for b in range(n):
                P[i, a, b] += Q[a, b]
        if not _points(x, P, i, c, sigmas, i, L):
            return False
    return True


def _ukf_update(x, P, sigmas, H, Wm, Wc, R, z, rows, out):
    """batched.ukf_update with the linear measurement H (sigmas_h = sigmas H^T) in
    place, then P = (P + P^T) / 2 (FaultUKF's symmetrisation); out[i] = x[i]."""
    K = sigmas.shape[1]
    n = sigmas.shape[2]
    p = H.shape[0]
    zs = np.empty((K, p))
    dz = np.empty((K, p))
    zp = np.empty(p)
    S = np.empty((p, p))
    A = np.empty((p, 2 * p))
    Pxz = np.empty((n, p))
    Kg = np.empty((n, p))
    SK = np.empty((p, n))
    Pn = np.empty((n, n))
    for r in range(rows.shape[0]):
        i = rows[r]
        for k in range(K):
            for c in range(p):
                acc = 0.0
                for b in range(n):
                    acc += sigmas[i, k, b] * H[c, b]
                zs[k, c] = acc
        for c in range(p):
            acc = 0.0
            for k in range(K):
                acc += Wm[k] * zs[k, c]
            zp[c] = acc
        for k in range(K):
            for c in range(p):
                dz[k, c] = zs[k, c] - zp[c]
        for c in range(p):
            for d in range(p):
                acc = 0.0
                for k in range(K):
                    acc += (dz[k, c] * Wc[k]) * dz[k, d]
                S[c, d] = acc + R[c, d]
        _invert(S, A)
        # P_xz = sum_k Wc_k (X_k - x)(Z_k - z)^T, K = P_xz S^-1
        for a in range(n):
            for c in range(p):
                acc = 0.0
                for k in range(K):
                    acc += ((sigmas[i, k, a] - x[i, a]) * Wc[k]) * dz[k, c]
                Pxz[a, c] = acc
        for a in range(n):
            for c in range(p):
                acc = 0.0
                for d in range(p):
                    acc += Pxz[a, d] * A[d, p + c]
                Kg[a, c] = acc
        for c in range(p):
            zp[c] = z[r, c] - zp[c]  # the innovation
        for a in range(n):
            acc = 0.0
            for c in range(p):
                acc += Kg[a, c] * zp[c]
            x[i, a] += acc
        # P - K (S K^T), symmetrised
        for c in range(p):
            for a in range(n):
                acc = 0.0
                for d in range(p):
                    acc += S[c, d] * Kg[a, d]
                SK[c, a] = acc
        for a in range(n):
            for b in range(n):
                acc = 0.0
                for c in range(p):
                    acc += Kg[a, c] * SK[c, b]
                Pn[a, b] = P[i, a, b] - acc
        for a in range(n):
            for b in range(n):
                P[i, a, b] = 0.5 * (Pn[a, b] + Pn[b, a])
            out[i, a] = x[i, a]


_HELPERS = (_invert, _points)
_PY = {f.__name__[1:]: f for f in (_ekf_update, _ekf_predict, _ukf_sigmas, _ukf_prior,
                                   _ukf_update)}
# the lines that read a dimension from an argument's shape, in the kernels and helpers:
# constants in a specialized kernel
_DIM_LINES = {"n": ("    n = x.shape[1]\n", "    n = sf.shape[2]\n", "    n = sigmas.shape[2]\n"),
              "p": ("    p = H.shape[0]\n", "    p = S.shape[0]\n"),
              "K": ("    K = sf.shape[1]\n", "    K = sigmas.shape[1]\n")}
# batches from which a kernel is specialized: below, the generic kernel (a specialized
# one compiles once per machine and dimensions, about a second, which a few runs do not
# repay)
SPECIALIZE_ROWS = 32


def get(name, rows=0, **dims):
    """The compiled kernel ``name``, or None without numba.

    For a batch of ``rows`` >= :data:`SPECIALIZE_ROWS` runs and the dimensions ``dims``
    (``n`` states, ``p`` outputs, ``K`` sigma points: read from the arrays the kernel is
    called with, never assumed), the kernel compiled with those dimensions as
    constants: its loops have constant trip counts, which the compiler unrolls (the UKF
    update about 2x faster at n = 5, p = 2). The operations and their order are the
    same, and without fast-math the compiler may not reassociate or contract them: the
    numbers are bitwise those of the generic kernel (``tests/test_batched_kalman.py``).
    """
    if not _kernels.numba_available():
        return None
    special = bool(dims) and rows >= SPECIALIZE_ROWS
    key = (name, *dims.items()) if special else name
    fn = _COMPILED.get(key)
    if fn is None:
        fn = _COMPILED[key] = _specialized(name, dims) if special else _generic(name)
    return fn


_BOUND = []


def _generic(name):
    from .._cache import njit

    if not _BOUND:  # the kernels call the compiled helpers: bind them first
        g = globals()
        for fn in _HELPERS:
            g[fn.__name__] = njit(fn, fastmath=False)
        _BOUND.append(True)
    return njit(_PY[name], fastmath=False)


def _specialized(name, dims):
    """The kernel and its helpers from generated source with ``dims`` as constants."""
    import inspect

    sources = []
    for fn in (*_HELPERS, _PY[name]):
        src = inspect.getsource(fn)
        for dim, value in dims.items():
            for line in _DIM_LINES[dim]:
                src = src.replace(line, line.split("=")[0] + f"= {int(value)}\n")
        sources.append(src)
    fn = _kernels.compiled_source(sources, f"sftc_{name}")
    return get(name) if fn is None else fn  # no writable directory: the generic kernel
