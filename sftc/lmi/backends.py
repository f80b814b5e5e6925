"""SDP back-ends for the design LMIs: cvxpy (CLARABEL, SCS, CVXOPT) and picos (CVXOPT).

Both build the same matrices from :mod:`sftc.lmi.theorems`. Every solve gets a finite
iteration limit and time budget: an interior-point solver without a cap can run for
minutes on a hard feasible problem (:doc:`/solvers`). The cvxpy back-end keeps each
compiled problem and re-solves it with new :class:`cvxpy.Parameter` values (DPP), so
sweeps over gamma or the region do not recompile.

Two problem modes:

``"design"``
    gamma free: minimise gamma; gamma fixed: feasibility. Every LMI ``<= -delta I`` and
    ``P >= delta I``. Without a disturbance there is no gamma and the problem is
    homogeneous, so it is solved in ``"margin"`` mode instead (a well-posed normalisation).
``"margin"``
    maximise the common margin ``t`` with every LMI ``<= -t I``, ``P >= t I`` and
    ``trace(P) = dim(P)``. Its optimum ``t*`` says how far from feasible a request is.
``"phase1"``
    gamma fixed: maximise ``t <= 1`` with every LMI ``<= -t I``, ``P >= t I`` and
    ``trace(P) <= 1e4 dim(P)``. Always feasible (no infeasibility detection needed,
    which CVXOPT and CLARABEL get wrong near the boundary); the request is feasible when
    ``t* > 0``. With a fixed gamma, (31)/(45) are not homogeneous in P, hence a bound
    rather than the equality of ``"margin"``. Used by the refinement of gamma.
"""

import operator
import time
import warnings

import numpy as np

from ..exceptions import BackendUnavailableError, require

from .theorems import Ops, lmi_31, lmi_32, lmi_45, lmi_region

__all__ = ["SOLVERS", "SDPSpec", "CvxpyBackend", "PicosBackend", "get_backend"]

DEFAULT_MAX_ITERS = 500
# phase-1 mode: bound on trace(P) / dim(P) (scaled coordinates, where P0 = I)
PHASE1_TRACE = 1e4
DEFAULT_TIME_LIMIT = 60.0

# backend -> solvers it accepts (first is the default)
SOLVERS = {"cvxpy": ("CLARABEL", "SCS", "CVXOPT"), "picos": ("CVXOPT",)}


class SDPSpec:
    """Structure of one SDP (which LMIs, which quantities are variables).

    Without a disturbance there is no bound gamma to minimise, and the problem is solved
    in ``"margin"`` mode (see the module docstring).

    Examples
    --------
    >>> import numpy as np
    >>> from sftc.lmi.theorems import LMIData
    >>> data = LMIData(SA=[[0.5]], C=[[1.0]], SDd=np.zeros((1, 0)))
    >>> spec = SDPSpec(data, theorem=1, with_disturbance=False, gamma_free=True,
    ...                epsilon_free=False, mode="design")
    >>> spec.mode, spec.gamma_free
    ('margin', False)
    """

    def __init__(self, data, theorem, with_disturbance, gamma_free, epsilon_free, mode,
                 region=None):
        self.data = data
        # None: the disk (32)/(46) with center and radius as parameters; else a region
        # whose LMIs (sftc.regions) are built into the problem
        self.region = region
        self.theorem = theorem
        self.with_disturbance = with_disturbance
        self.gamma_free = gamma_free and with_disturbance
        self.epsilon_free = epsilon_free and theorem == 2
        self.mode = mode if with_disturbance else "margin"

    def key(self):
        """Hashable structure of the problem (the cache key of compiled problems).

        Examples
        --------
        >>> import numpy as np
        >>> from sftc.lmi.theorems import LMIData
        >>> data = LMIData(SA=[[0.5]], C=[[1.0]], SDd=[[1.0]])
        >>> SDPSpec(data, 1, True, True, False, "design").key()
        (1, True, True, False, 'design')
        """
        key = (self.theorem, self.with_disturbance, self.gamma_free, self.epsilon_free,
               self.mode)
        return key if self.region is None else key + (self.region,)


def spec_lmis(spec, P, Q, gamma, epsilon, center, radius_sq, ops):
    """The LMI matrices of one :class:`SDPSpec`, as a list: (31) or (45), then the
    region's. Without a fixed region the disk (32) takes ``center`` and ``radius_sq`` as
    given (cvxpy parameters when a compiled problem is re-used over disks), which is
    where this departs from :func:`sftc.lmi.theorems.design_lmis`."""
    d = spec.data
    mats = []
    if spec.theorem == 1:
        if spec.with_disturbance:
            mats.append(lmi_31(d, P, Q, gamma, ops))
    else:
        mats.append(lmi_45(d, P, Q, gamma, epsilon, ops,
                           with_disturbance=spec.with_disturbance))
    if spec.region is None:
        mats.append(lmi_32(d, P, Q, center, radius_sq, ops))
    else:
        mats.extend(lmi_region(d, P, Q, spec.region, ops))
    return mats


_CVXPY_SOLVERS = []


def _cvxpy_solvers(cp):
    """``cvxpy.installed_solvers()``, asked once per process: it tries to import every
    solver cvxpy knows (about 30, most of them absent), which costs more than a
    millisecond per call, and a design builds a back-end each time."""
    if not _CVXPY_SOLVERS:
        _CVXPY_SOLVERS.extend(cp.installed_solvers())
    return _CVXPY_SOLVERS


class CvxpyBackend:
    """cvxpy back-end with a cache of compiled (DPP) problems.

    Examples
    --------
    Maximise the common margin of the disk LMI (32) for ``e+ = 0.5 e - L1 e`` and the
    disk D(0, 0.5): ``L1 = 0.5`` puts the pole at the center.

    >>> import numpy as np
    >>> from sftc.lmi.theorems import LMIData
    >>> spec = SDPSpec(LMIData(SA=[[0.5]], C=[[1.0]], SDd=np.zeros((1, 0))), 1, False,
    ...                True, False, "margin")
    >>> res = CvxpyBackend().solve(spec, center=0.0, radius_sq=0.25, delta=0.0)
    >>> res["status"], round(res["t"], 4), round(float(res["Q"][0, 0] / res["P"][0, 0]), 3)
    ('optimal', 0.25, 0.5)
    """

    name = "cvxpy"

    def __init__(self, solver=None, max_iters=DEFAULT_MAX_ITERS, time_limit=DEFAULT_TIME_LIMIT):
        import cvxpy as cp

        self.cp = cp
        self.solver = solver or "CLARABEL"
        if self.solver not in _cvxpy_solvers(cp):
            extra = {"SCS": "scs", "CVXOPT": "cvxopt"}.get(self.solver, "all")
            raise BackendUnavailableError(
                f"solver {self.solver!r} is not installed for cvxpy; install it with: "
                f"pip install 'sftc[{extra}]'"
            )
        self.max_iters = int(max_iters)
        self.time_limit = float(time_limit)
        self._cache = {}

    def _options(self):
        if self.solver == "CLARABEL":
            return {"max_iter": self.max_iters, "time_limit": self.time_limit}
        if self.solver == "SCS":
            return {"max_iters": max(self.max_iters, 20000), "time_limit_secs": self.time_limit,
                    "eps_abs": 1e-9, "eps_rel": 1e-9}
        # CVXOPT has no time limit option; its default Cholesky KKT solver fails ("Solver
        # failed") on nearly singular systems near the optimum, the LDL one does not
        return {"max_iters": self.max_iters, "kktsolver": "robust"}

    def _build(self, spec):
        cp = self.cp
        d = spec.data
        nb, p = d.nstates, d.noutputs
        P = cp.Variable((nb, nb), symmetric=True, name="P")
        Q = cp.Variable((nb, p), name="Q")
        par = {"center": cp.Parameter(name="center"),
               "radius_sq": cp.Parameter(nonneg=True, name="radius_sq"),
               "delta": cp.Parameter(nonneg=True, name="delta")}
        gamma = cp.Variable(nonneg=True, name="gamma") if spec.gamma_free else (
            cp.Parameter(nonneg=True, name="gamma") if spec.with_disturbance else None)
        if spec.theorem == 2:
            epsilon = (cp.Variable(nonneg=True, name="epsilon") if spec.epsilon_free
                       else cp.Parameter(nonneg=True, name="epsilon"))
        else:
            epsilon = None
        if not spec.gamma_free and gamma is not None:
            par["gamma"] = gamma
        if spec.theorem == 2 and not spec.epsilon_free:
            par["epsilon"] = epsilon
        mats = spec_lmis(spec, P, Q, gamma, epsilon, par["center"], par["radius_sq"],
                     Ops(cp.bmat, operator.matmul))
        cons = []
        if spec.mode == "margin":
            t = cp.Variable(name="t")
            for M in mats:
                cons.append(M << -t * np.eye(M.shape[0]))
            cons += [P >> t * np.eye(nb), cp.trace(P) == nb]
            if spec.gamma_free:
                cons.append(gamma <= 1e6)
            objective = cp.Maximize(t)
        elif spec.mode == "phase1":
            t = cp.Variable(name="t")
            for M in mats:
                cons.append(M << -t * np.eye(M.shape[0]))
            cons += [P >> t * np.eye(nb), cp.trace(P) <= PHASE1_TRACE * nb, t <= 1.0]
            objective = cp.Maximize(t)
        else:
            t = None
            for M in mats:
                cons.append(M << -par["delta"] * np.eye(M.shape[0]))
            cons.append(P >> par["delta"] * np.eye(nb))
            objective = cp.Minimize(gamma) if spec.gamma_free else cp.Minimize(0)
        prob = cp.Problem(objective, cons)
        return {"problem": prob, "P": P, "Q": Q, "gamma": gamma, "epsilon": epsilon,
                "t": t, "par": par}

    def solve(self, spec, *, center, radius_sq, delta, gamma=None, epsilon=None):
        """Solve ``spec`` for the disk ``(center, radius_sq)`` and strictness ``delta``.

        Returns a dict with ``status``, ``solver``, ``backend``, ``time`` (s), the
        solution ``P``, ``Q`` (None when the solver returned no point, or raised: a
        ``"solver_error: ..."`` status never comes with a point), ``gamma``,
        ``epsilon``, the margin ``t`` (margin mode) and ``warnings``, the messages of the
        warnings the solve raised (captured, not printed). The variables are cleared
        before each solve. Nothing is verified here; see :mod:`sftc.lmi.certificate`.

        Examples
        --------
        >>> import numpy as np
        >>> from sftc.lmi.theorems import LMIData
        >>> spec = SDPSpec(LMIData(SA=[[0.5]], C=[[1.0]], SDd=np.zeros((1, 0))), 1, False,
        ...                True, False, "margin")
        >>> res = CvxpyBackend().solve(spec, center=0.0, radius_sq=0.25, delta=0.0)
        >>> sorted(res)
        ['P', 'Q', 'backend', 'epsilon', 'gamma', 'solver', 'status', 't', 'time', 'warnings']
        """
        cp = self.cp
        key = spec.key() + (id(spec.data),)
        if key not in self._cache:
            self._cache[key] = self._build(spec)
            # the entry holds the data it was built from, so that its id stays unique
            self._cache[key]["data"] = spec.data
        built = self._cache[key]
        par = built["par"]
        par["center"].value = float(center)
        par["radius_sq"].value = float(radius_sq)
        par["delta"].value = float(delta)
        if "gamma" in par:
            par["gamma"].value = float(gamma)
        if "epsilon" in par:
            par["epsilon"].value = float(epsilon)
        prob = built["problem"]
        # a solve that fails must not leave the previous solve's point behind
        for name in ("P", "Q", "gamma", "epsilon", "t"):
            var = built[name]
            if isinstance(var, cp.Variable):
                var.value = None
        failed = False
        t0 = time.perf_counter()
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                prob.solve(solver=self.solver, **self._options())
                status = prob.status
            except (cp.error.SolverError, ArithmeticError) as exc:  # CVXOPT: ArithmeticError
                status, failed = f"solver_error: {type(exc).__name__}: {exc}", True
        elapsed = time.perf_counter() - t0
        out = {"status": status, "solver": self.solver, "backend": self.name,
               "time": elapsed, "P": None, "Q": None, "gamma": gamma, "epsilon": epsilon,
               "t": None, "warnings": tuple(str(w.message) for w in caught)}
        if not failed and built["P"].value is not None and built["Q"].value is not None:
            out["P"] = np.array(built["P"].value, dtype=float)
            out["Q"] = np.array(built["Q"].value, dtype=float)
            if spec.gamma_free and built["gamma"].value is not None:
                out["gamma"] = float(built["gamma"].value)
            if spec.epsilon_free and built["epsilon"].value is not None:
                out["epsilon"] = float(built["epsilon"].value)
            if built["t"] is not None and built["t"].value is not None:
                out["t"] = float(built["t"].value)
        return out


class PicosBackend:
    """picos back-end (solver CVXOPT), rebuilt at each solve.

    Needs the ``picos`` extra; the interface is that of :class:`CvxpyBackend`.

    Examples
    --------
    >>> SOLVERS["picos"], PicosBackend.name
    (('CVXOPT',), 'picos')
    """

    name = "picos"

    def __init__(self, solver=None, max_iters=100, time_limit=DEFAULT_TIME_LIMIT):
        self.pc = require("picos", "picos")
        self.solver = solver or "CVXOPT"
        if self.solver.lower() not in self.pc.available_solvers():
            raise BackendUnavailableError(
                f"solver {self.solver!r} is not available to picos; install it with: "
                "pip install 'sftc[picos]'"
            )
        self.max_iters = int(max_iters)
        self.time_limit = float(time_limit)

    def solve(self, spec, *, center, radius_sq, delta, gamma=None, epsilon=None):
        """As :meth:`CvxpyBackend.solve` (same arguments and result keys)."""
        pc = self.pc
        d = spec.data
        nb, p = d.nstates, d.noutputs
        prob = pc.Problem()
        P = pc.SymmetricVariable("P", nb)
        Q = pc.RealVariable("Q", (nb, p))
        g = pc.RealVariable("gamma") if spec.gamma_free else gamma
        e = (pc.RealVariable("epsilon") if spec.epsilon_free else epsilon) \
            if spec.theorem == 2 else None

        def const(a):
            return pc.Constant(a) if isinstance(a, np.ndarray) else a

        def bmat(rows):
            return pc.block([[const(b) for b in row] for row in rows])

        def mm(a, b):  # picos uses '*' for the matrix product ('@' is Kronecker)
            return const(a) * const(b)

        mats = spec_lmis(spec, P, Q, g, e, float(center), float(radius_sq), Ops(bmat, mm))
        if spec.gamma_free:
            prob.add_constraint(g >= 0)
        if spec.epsilon_free:
            prob.add_constraint(e >= 0)
        if spec.mode == "margin":
            t = pc.RealVariable("t")
            for M in mats:
                prob.add_constraint(M << -t * np.eye(M.shape[0]))
            prob.add_constraint(P >> t * np.eye(nb))
            prob.add_constraint(pc.trace(P) == nb)
            if spec.gamma_free:
                prob.add_constraint(g <= 1e6)
            prob.set_objective("max", t)
        elif spec.mode == "phase1":
            t = pc.RealVariable("t")
            for M in mats:
                prob.add_constraint(M << -t * np.eye(M.shape[0]))
            prob.add_constraint(P >> t * np.eye(nb))
            prob.add_constraint(pc.trace(P) <= PHASE1_TRACE * nb)
            prob.add_constraint(t <= 1.0)
            prob.set_objective("max", t)
        else:
            t = None
            for M in mats:
                prob.add_constraint(M << -delta * np.eye(M.shape[0]))
            prob.add_constraint(P >> delta * np.eye(nb))
            if spec.gamma_free:
                prob.set_objective("min", g)
        prob.options.max_iterations = self.max_iters
        if self.solver != "CVXOPT":  # CVXOPT has no time limit: the iteration cap bounds it
            prob.options.timelimit = self.time_limit
        failed = False
        t0 = time.perf_counter()
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                sol = prob.solve(solver=self.solver.lower(), primals=None, verbosity=0)
                status = str(sol.claimedStatus)
            except Exception as exc:  # picos raises several unrelated types on failure
                status, failed = f"solver_error: {exc}", True
        elapsed = time.perf_counter() - t0
        out = {"status": status, "solver": self.solver, "backend": self.name,
               "time": elapsed, "P": None, "Q": None, "gamma": gamma, "epsilon": epsilon,
               "t": None, "warnings": tuple(str(w.message) for w in caught)}
        if failed:  # the problem is built afresh: no stale point, but no point either
            return out
        try:
            out["P"] = np.array(P.value, dtype=float).reshape(nb, nb)
            out["Q"] = np.array(Q.value, dtype=float).reshape(nb, p)
            if spec.gamma_free:
                out["gamma"] = float(g.value)
            if spec.epsilon_free:
                out["epsilon"] = float(e.value)
            if t is not None:
                out["t"] = float(t.value)
        except Exception:  # no primal values were set
            out["P"] = out["Q"] = None
        return out


def get_backend(backend, solver=None, **options):
    """Instantiate a back-end by name (``"cvxpy"`` or ``"picos"``).

    Examples
    --------
    >>> b = get_backend("cvxpy")
    >>> b.name, b.solver
    ('cvxpy', 'CLARABEL')
    >>> get_backend("mosek")
    Traceback (most recent call last):
    ...
    ValueError: backend must be one of 'cvxpy', 'picos'; found 'mosek'
    """
    if backend not in SOLVERS:
        raise ValueError(
            f"backend must be one of {', '.join(map(repr, SOLVERS))}; found {backend!r}"
        )
    if solver is not None:
        if not isinstance(solver, str) or solver.upper() not in SOLVERS[backend]:
            raise ValueError(
                f"solver for backend {backend!r} must be one of "
                f"{', '.join(map(repr, SOLVERS[backend]))}; found {solver!r}"
            )
        solver = solver.upper()
    cls = CvxpyBackend if backend == "cvxpy" else PicosBackend
    return cls(solver=solver, **options)
