"""The design SDPs handed to CLARABEL directly, without a modelling layer.

:class:`~sftc.lmi.backends.CvxpyBackend` compiles every problem structure once (tens of
milliseconds on the paper's sizes) and then re-solves it with new parameters. A probe
that is solved once or twice per design, like the fixed-gamma probes of the gamma
refinement (:meth:`sftc.UIODesignProblem.solve`), pays that compilation each time.
:class:`ClarabelDirect` builds the same problem in CLARABEL's standard form in about a
millisecond instead: every LMI of :mod:`sftc.lmi.theorems` is affine in the decision
variables, so evaluating it with numpy (as the certificate does) at zero and at each
unit vector gives its constant and its coefficient matrices exactly -- the very
functions that build the cvxpy constraints and the certificate's matrices.

Standard form (CLARABEL): minimise ``c^T x`` subject to ``b - A x`` in a product of
cones; a constraint ``S(x) >= 0`` (PSD) enters as the scaled upper triangle of ``S``
stacked by columns, off-diagonal entries times sqrt(2) (CLARABEL's ``PSDTriangleConeT``).

The modes are those of :mod:`sftc.lmi.backends` with the same constraints: ``"design"``
(every LMI ``<= -delta I``, ``P >= delta I``; minimise gamma when it is free),
``"margin"`` (maximise ``t``, ``trace(P) = dim``) and ``"phase1"`` (maximise ``t <= 1``,
``trace(P) <= 1e4 dim``). Nothing here is verified; see :mod:`sftc.lmi.certificate`.

Examples
--------
The margin of the disk LMI (32) for ``e+ = 0.5 e - L1 e`` and the disk D(0, 0.5), as in
:class:`~sftc.lmi.backends.CvxpyBackend`:

>>> import numpy as np
>>> from sftc.lmi.backends import SDPSpec
>>> from sftc.lmi.theorems import LMIData
>>> spec = SDPSpec(LMIData(SA=[[0.5]], C=[[1.0]], SDd=np.zeros((1, 0))), 1, False,
...                True, False, "margin")
>>> res = ClarabelDirect().solve(spec, center=0.0, radius_sq=0.25, delta=0.0)
>>> res["status"], round(res["t"], 4), round(float(res["Q"][0, 0] / res["P"][0, 0]), 3)
('optimal', 0.25, 0.5)
"""

import functools
import operator
import time

import numpy as np

from .backends import DEFAULT_MAX_ITERS, DEFAULT_TIME_LIMIT, PHASE1_TRACE, spec_lmis
from .theorems import Ops

__all__ = ["ClarabelDirect", "svec"]

# CLARABEL's status -> the cvxpy status string the rest of sftc reads (as cvxpy maps it)
_STATUS = {"Solved": "optimal", "AlmostSolved": "optimal_inaccurate",
           "PrimalInfeasible": "infeasible", "AlmostPrimalInfeasible": "infeasible_inaccurate",
           "DualInfeasible": "unbounded", "AlmostDualInfeasible": "unbounded_inaccurate",
           "MaxIterations": "user_limit", "MaxTime": "user_limit"}
_SQRT2 = np.sqrt(2.0)


def _block(rows):
    """``numpy.block`` for a list of rows of 2-D arrays, without its generality (the
    standard form evaluates the LMIs once per decision variable)."""
    if not all(getattr(b, "ndim", 0) == 2 for r in rows for b in r):
        return np.block(rows)
    heights = [r[0].shape[0] for r in rows]
    widths = [b.shape[1] for b in rows[0]]
    out = np.empty((sum(heights), sum(widths)))
    i = 0
    for r, h in zip(rows, heights):
        j = 0
        for b, w in zip(r, widths):
            out[i:i + h, j:j + w] = b
            j += w
        i += h
    return out


_OPS = Ops(_block, operator.matmul)


def svec(M):
    """Upper triangle of the symmetric part of ``M`` by columns, off-diagonal entries
    times sqrt(2), in the order of CLARABEL's ``PSDTriangleConeT``.

    The dot product of ``svec(A)`` and ``svec(B)`` is the trace inner product of A and B.
    A stack of matrices (..., n, n) gives one svec per matrix (..., n (n + 1) / 2).

    Examples
    --------
    >>> svec(np.array([[1.0, 2.0], [2.0, 3.0]])).round(4).tolist()
    [1.0, 2.8284, 3.0]
    """
    M = np.asarray(M, float)
    r, c, w = _svec_index(M.shape[-1])
    S = (M + np.swapaxes(M, -1, -2)) / 2
    return w * S[..., r, c]


@functools.lru_cache(maxsize=None)
def _svec_index(n):
    """Rows, columns and weights of :func:`svec` for an n x n matrix (made once per n:
    the standard form takes the svec of one coefficient matrix per variable and LMI)."""
    r, c = np.triu_indices(n)
    order = np.lexsort((r, c))  # by column, then row
    out = r[order], c[order], np.where(r[order] == c[order], 1.0, _SQRT2)
    for a in out:
        a.setflags(write=False)  # shared by every call
    return out


class ClarabelDirect:
    """CLARABEL on the standard form of a design SDP (see the module docstring).

    The interface is that of :meth:`sftc.lmi.backends.CvxpyBackend.solve` (same
    arguments and result keys); ``backend`` is ``"clarabel"``.

    Parameters
    ----------
    max_iters : int, optional
        Iteration limit of CLARABEL (default as the cvxpy back-end).
    time_limit : float, optional
        Time budget of one solve in seconds.
    """

    name = "clarabel"

    def __init__(self, max_iters=DEFAULT_MAX_ITERS, time_limit=DEFAULT_TIME_LIMIT):
        import clarabel  # installed with cvxpy (its default SDP solver)

        self.clarabel = clarabel
        self.max_iters = int(max_iters)
        self.time_limit = float(time_limit)

    def _layout(self, spec):
        """Offsets of the variables in x: P (upper triangle by columns), Q (by rows),
        then gamma, epsilon and t where they are variables."""
        d = spec.data
        nb, p = d.nstates, d.noutputs
        lay = {"nP": nb * (nb + 1) // 2, "nQ": nb * p}
        k = lay["nP"] + lay["nQ"]
        for name, free in (("gamma", spec.gamma_free), ("epsilon", spec.epsilon_free),
                           ("t", spec.mode in ("margin", "phase1"))):
            lay[name] = k if free else None
            k += bool(free)
        lay["n"] = k
        r, c = np.triu_indices(nb)
        order = np.lexsort((r, c))
        lay["rc"] = (r[order], c[order])
        return lay

    def _unpack(self, x, spec, lay, gamma, epsilon):
        d = spec.data
        nb, p = d.nstates, d.noutputs
        r, c = lay["rc"]
        P = np.zeros((nb, nb))
        P[r, c] = x[:lay["nP"]]
        P[c, r] = x[:lay["nP"]]
        Q = np.reshape(x[lay["nP"]:lay["nP"] + lay["nQ"]], (nb, p))
        g = x[lay["gamma"]] if lay["gamma"] is not None else gamma
        e = x[lay["epsilon"]] if lay["epsilon"] is not None else epsilon
        t = x[lay["t"]] if lay["t"] is not None else None
        return P, Q, g, e, t

    def solve(self, spec, *, center, radius_sq, delta, gamma=None, epsilon=None):
        """Solve ``spec`` for the disk ``(center, radius_sq)`` and strictness ``delta``.

        Returns the dict of :meth:`sftc.lmi.backends.CvxpyBackend.solve`.
        """
        from scipy import sparse

        cl = self.clarabel
        d = spec.data
        nb = d.nstates
        lay = self._layout(spec)
        n = lay["n"]
        ops = _OPS

        def lmis(x):
            P, Q, g, e, _ = self._unpack(x, spec, lay, gamma, epsilon)
            return spec_lmis(spec, P, Q, g, e, center, radius_sq, ops)

        # every LMI and P itself are affine in x: constant and one coefficient per variable
        zero = np.zeros(n)
        M0 = lmis(zero) + [np.zeros((nb, nb))]
        cols = []
        for j in range(n):
            if j == lay["t"]:
                continue
            x = zero.copy()
            x[j] = 1.0
            P = self._unpack(x, spec, lay, gamma, epsilon)[0]
            cols.append((j, [M - M_0 for M, M_0 in zip(lmis(x), M0[:-1])] + [P]))

        # linear rows b - a x first, in CLARABEL's cone order: = 0 (zero cone), then
        # >= 0 (nonnegative cone)
        def unit(k, v=1.0):
            row = np.zeros(n)
            row[k] = v
            return row

        tr = np.zeros(n)
        r, c = lay["rc"]
        tr[:lay["nP"]] = (r == c)
        zero_rows = [(tr, float(nb))] if spec.mode == "margin" else []
        nonneg = [(unit(lay[name], -1.0), 0.0) for name in ("gamma", "epsilon")
                  if lay[name] is not None]  # nonneg variables
        if spec.mode == "margin" and lay["gamma"] is not None:
            nonneg.append((unit(lay["gamma"]), 1e6))
        elif spec.mode == "phase1":
            nonneg += [(tr, PHASE1_TRACE * nb), (unit(lay["t"]), 1.0)]
        blocks_A, blocks_b, cones = [], [], []
        for rows, cone in ((zero_rows, cl.ZeroConeT), (nonneg, cl.NonnegativeConeT)):
            if rows:
                blocks_A.append(np.array([row for row, _ in rows]))
                blocks_b.append(np.array([b for _, b in rows]))
                cones.append(cone(len(rows)))
        # PSD rows: S_i = -M_i(x) - s I >= 0 for the LMIs and S_P = P - s I >= 0, with
        # s = t (margin, phase1) or delta (design); b - A x = svec(S)
        sizes = [M.shape[0] for M in M0]
        for i, size in enumerate(sizes):
            sign = 1.0 if i == len(sizes) - 1 else -1.0  # P enters with +, the LMIs with -
            base = sign * M0[i] - (0.0 if lay["t"] is not None else delta) * np.eye(size)
            Ai = np.zeros((size * (size + 1) // 2, n))
            # one svec of the stacked coefficient matrices of every variable
            Ai[:, [j for j, _ in cols]] = -sign * svec(np.array([m[i] for _, m in cols])).T
            if lay["t"] is not None:
                Ai[:, lay["t"]] = svec(np.eye(size))
            blocks_b.append(svec(base))
            blocks_A.append(Ai)
            cones.append(cl.PSDTriangleConeT(size))
        A = sparse.csc_matrix(np.vstack(blocks_A))
        b = np.concatenate(blocks_b)
        q = np.zeros(n)
        if lay["t"] is not None:
            q[lay["t"]] = -1.0  # maximise t
        elif lay["gamma"] is not None:
            q[lay["gamma"]] = 1.0  # minimise gamma
        settings = cl.DefaultSettings()
        settings.verbose = False
        settings.max_iter = self.max_iters
        settings.time_limit = self.time_limit
        t0 = time.perf_counter()
        status, x = "solver_error: no solution", None
        try:
            sol = cl.DefaultSolver(sparse.csc_matrix((n, n)), q, A, b, cones, settings).solve()
            status = _STATUS.get(str(sol.status), f"solver_error: {sol.status}")
            x = np.asarray(sol.x, float)
        except Exception as exc:  # noqa: BLE001 - reported as a status, as cvxpy's errors
            status = f"solver_error: {type(exc).__name__}: {exc}"
        elapsed = time.perf_counter() - t0
        out = {"status": status, "solver": "CLARABEL", "backend": self.name, "time": elapsed,
               "P": None, "Q": None, "gamma": gamma, "epsilon": epsilon, "t": None,
               "warnings": ()}
        if x is not None and x.shape == (n,) and np.all(np.isfinite(x)) \
                and not status.startswith(("solver_error", "infeasible", "unbounded")):
            P, Q, g, e, t = self._unpack(x, spec, lay, gamma, epsilon)
            out.update(P=P, Q=np.array(Q), gamma=None if g is None else float(g),
                       epsilon=None if e is None else float(e),
                       t=None if t is None else float(t))
        return out
