"""Fast fixed-step discrete form of the MMP model: SDIRK2/RK4 steppers, MMPDiscrete.

Part of :mod:`sftc.plants.mmp`, which re-exports the public names. The numpy code here
is the reference; :mod:`._kernels` is its compiled (numba) counterpart.
"""

import math
import numbers

import numpy as np

from ... import _kernels
from . import _kernels as _mmp_kernels
from ._numerics import (_TANGENT_STEP, _FD_FLOOR, _MAX_HALVINGS_LIMIT, _NEWTON_MAXITER,
                        _NEWTON_TOL, _SCALE_RATIO, _SDIRK_GAMMA, _SQRT_EPS, _STATE_SCALE,
                        DEFAULT_MAX_HALVINGS, newton_failure)
from ._parameters import INPUT_NAMES, OUTPUT_NAMES, STATE_NAMES, _check_params
from ._physics import _as_inputs, _as_states, _check_outputs, _measured, _rhs


# ---------------------------------------------------------------------------------------
# Fast fixed-step discrete form
# ---------------------------------------------------------------------------------------

# Default number of internal sub-steps per 1 ms sample, see :func:`mmp_step`.
DEFAULT_SUBSTEPS = 4
# Default sub-step scheme of :func:`mmp_step` (L-stable SDIRK of order 2).
DEFAULT_METHOD = "sdirk2"

_EYE4 = np.eye(4)


def _f_and_jacobian(y, w, d, p):
    """f(y) and a forward-difference Jacobian, in one stacked evaluation; y (N, 4)."""
    n = y.shape[0]
    delta = _SQRT_EPS * np.maximum(np.abs(y), _FD_FLOOR)  # (N, 4)
    Y = np.repeat(y[None], 5, axis=0)  # (5, N, 4): y, then y + delta_j e_j
    j = np.arange(4)
    Y[1 + j, :, j] += delta.T
    F = _rhs(Y.reshape(5 * n, 4), np.tile(w, 5), np.tile(d, 5), p).reshape(5, n, 4)
    J = ((F[1:] - F[0]) / delta.T[:, :, None]).transpose(1, 2, 0)  # J[n, i, j]
    return F[0], J


def _iteration_inverse(J, gh):
    """The inverse of I - gh J in the scaled coordinates y / _STATE_SCALE; J (N, 4, 4)."""
    return np.linalg.inv(_EYE4 - gh[:, None, None] * (J * _SCALE_RATIO))


def _newton_matrix(y, w, d, p, gh):
    """f(y) and the inverse of I - gh J(y) in the scaled coordinates y / _STATE_SCALE."""
    f, J = _f_and_jacobian(y, w, d, p)
    return f, _iteration_inverse(J, gh)


def _tangent_matrix(y, w, d, p, gh):
    """The inverse of I - gh J(y), scaled, with J by central differences (the tangent's).

    ``J[:, j] = (f(y + delta_j e_j) - f(y - delta_j e_j)) / (2 delta_j)``, ``delta =
    1e-6 max(|y|, floor)`` (``_numerics._TANGENT_STEP``): about 2e-10 of rounding error
    relative, where the forward differences of the Newton matrix (which the iteration
    needs only roughly) carry sqrt(eps), which amplifies the few ulps by which two
    evaluations of nearly the same state differ (another backend, another order of
    operations in a filter's update) to 1e-7 in the Jacobian.
    """
    n = y.shape[0]
    delta = _TANGENT_STEP * np.maximum(np.abs(y), _FD_FLOOR)  # (N, 4)
    Y = np.repeat(y[None], 8, axis=0)  # (8, N, 4): y + delta_j e_j, then y - delta_j e_j
    j = np.arange(4)
    Y[j, :, j] += delta.T
    Y[4 + j, :, j] -= delta.T
    F = _rhs(Y.reshape(8 * n, 4), np.tile(w, 8), np.tile(d, 8), p).reshape(8, n, 4)
    J = ((F[:4] - F[4:]) / (2.0 * delta.T[:, :, None])).transpose(1, 2, 0)  # J[n, i, j]
    return _iteration_inverse(J, gh)


def _newton_stage(c, Y, w, d, p, gh, Minv):
    """Solve Y = c + gh f(Y) for all runs: simplified Newton from the guess Y.

    Per run: a run stops when its own scaled update is below the tolerance, and its
    iteration matrix is refreshed at its current iterate when its iteration contracts
    slowly (a valve opened or closed within the sub-step) or after three iterations.
    A run's numbers therefore do not depend on the other runs of the batch, and are
    those of the compiled per-run stepper (``sftc.plants.mmp._kernels``).
    The runs that have converged keep their iterate while the others go on.
    ``gh`` has shape (N,); ``Minv`` may be updated in place.

    Returns the iterates, ``Minv`` and per run -1.0 (converged) or the last scaled
    update (not converged in ``_NEWTON_MAXITER`` iterations; maybe NaN).
    """
    s = _STATE_SCALE
    prev = np.full(Y.shape[0], np.inf)
    ghc = gh[:, None]
    active = None  # mask of the runs still iterating; None: all of them
    for it in range(_NEWTON_MAXITER):
        G = (Y - c - ghc * _rhs(Y, w, d, p)) / s
        dz = (Minv @ G[..., None])[..., 0]
        size = np.abs(dz).max(axis=-1)
        done = size < _NEWTON_TOL
        redo = ~done & ((size > 0.3 * prev) | (it >= 2))
        if active is None:
            Y = Y - dz * s
            prev = size
        else:  # the converged runs keep their iterate
            Y = np.where(active[:, None], Y - dz * s, Y)
            redo &= active
            prev = np.where(active, size, prev)
        if active is None and redo.all():
            _, Minv = _newton_matrix(Y, w, d, p, gh)
        elif redo.any():
            r = np.flatnonzero(redo)
            _, Minv[r] = _newton_matrix(Y[r], w[r], d[r], p, gh[r])
        active = ~done if active is None else active & ~done
        if not active.any():
            return Y, Minv, np.full(Y.shape[0], -1.0)
    return Y, Minv, np.where(active, prev, -1.0)


def _sdirk2_substep(y, w, d, p, h):
    """One sub-step of the L-stable, stiffly accurate 2-stage SDIRK of order 2.

    ``h`` has shape (N,) (the runs' own sub-steps). Returns the new states, per run
    -1.0 (converged) or the last scaled Newton update of the stage that failed, and the
    first stages Y1.
    """
    g = _SDIRK_GAMMA
    h = np.broadcast_to(np.asarray(h, dtype=float), y.shape[:1])
    gh = g * h
    ghc = gh[:, None]
    s = _STATE_SCALE
    f0, Minv = _newton_matrix(y, w, d, p, gh)
    # stage 1: Y1 = y + g h f(Y1); guess: one linearly implicit Euler step
    Y1 = y + ghc * s * (Minv @ (f0 / s)[..., None])[..., 0]
    Y1, Minv, status = _newton_stage(y, Y1, w, d, p, gh, Minv)
    ok = status == -1.0
    if not ok.all():  # stage 2 for the runs whose stage 1 converged
        out = Y1.copy()
        r = np.flatnonzero(ok)
        if r.size:
            out[r], st = _sdirk2_stage2(y[r], Y1[r], w[r], d[r], p, h[r], Minv[r])
            status[r] = st
        return out, status, Y1
    return (*_sdirk2_stage2(y, Y1, w, d, p, h, Minv), Y1)


def _sdirk2_tangent(Y1, Y2, w, d, p, h, S):
    """The sensitivities S (N, 4, 4, in the scaled coordinates y / _STATE_SCALE) carried
    through accepted sub-steps with stages Y1, Y2 (N, 4) and steps h (N,).

    Differentiating the stage equations: ``dY1 = (I - gh J(Y1))^-1 dy``; the second
    stage's constant ``c = y + (1 - g)/g (Y1 - y)`` (``F1 = (Y1 - y) / gh``) gives
    ``dc = dy + (1 - g)/g (dY1 - dy)``; ``dY2 = (I - gh J(Y2))^-1 dc``, J the
    central-difference Jacobian of f (:func:`_tangent_matrix`) at the converged stages.
    The compiled stepper does the same (``_kernels._sdirk2_tangent``).
    """
    g = _SDIRK_GAMMA
    gh = g * h
    M1 = _tangent_matrix(Y1, w, d, p, gh)
    T = M1 @ S
    T = S + ((1.0 - g) / g) * (T - S)
    M2 = _tangent_matrix(Y2, w, d, p, gh)
    return M2 @ T


def _sdirk2_stage2(y, Y1, w, d, p, h, Minv):
    g = _SDIRK_GAMMA
    gh = g * h
    ghc = gh[:, None]
    s = _STATE_SCALE
    F1 = (Y1 - y) / ghc  # = f(Y1), from the stage equation
    # stage 2 (= the new state): Y2 = y + (1 - g) h f(Y1) + g h f(Y2);
    # guess: the stage equation linearised about Y1
    c = y + ((1.0 - g) * h)[:, None] * F1
    Y2 = Y1 + s * (Minv @ ((c + ghc * F1 - Y1) / s)[..., None])[..., 0]
    Y2, _, status = _newton_stage(c, Y2, w, d, p, gh, Minv)
    return Y2, status


def _sdirk2_adaptive(y, w, d, p, h, substeps, max_halvings, retries, S=None):
    """``substeps`` sub-steps of length ``h`` with step-size control, per run.

    A run whose Newton iteration does not converge retries the piece with half the
    step, down to ``h / 2**max_halvings``; after the two halves of a piece it goes on
    with the piece's step (as the recursion "two half steps in place of one" would),
    so that the step grows back at the boundaries of the longer steps. ``retries``
    (N,) counts the halvings, in place. Returns the new states and per run -1.0, or the
    failed Newton update at the smallest step (that run then stops where it failed).
    ``S`` (N, 4, 4), if given, is carried through every accepted sub-step, in place
    (:func:`_sdirk2_tangent`).
    """
    n = y.shape[0]
    unit = 1 << max_halvings  # a sub-step in units of the smallest step
    end = substeps * unit
    level = np.zeros(n, np.int64)
    pos = np.zeros(n, np.int64)
    status = np.full(n, -1.0)
    y = y.copy()
    rows = np.arange(n)
    while rows.size:
        lv = level[rows]
        hs = h / (2.0 ** lv)  # exact: a power of two
        Y, st, Y1 = _sdirk2_substep(y[rows], w[rows], d[rows], p, hs)
        ok = st == -1.0
        good = rows[ok]
        if S is not None and good.size:
            S[good] = _sdirk2_tangent(Y1[ok], Y[ok], w[good], d[good], p, hs[ok], S[good])
        y[good] = Y[ok]
        pos[good] += np.left_shift(1, max_halvings - level[good])
        for _ in range(max_halvings):  # the longer step again at its boundaries
            up = good[(level[good] > 0)
                      & (pos[good] % np.left_shift(1, max_halvings - level[good] + 1) == 0)]
            if not up.size:
                break
            level[up] -= 1
        bad = rows[~ok]
        lost = level[bad] >= max_halvings
        status[bad[lost]] = st[~ok][lost]
        again = bad[~lost]
        level[again] += 1
        retries[again] += 1
        rows = rows[(pos[rows] < end) & (status[rows] == -1.0)]
    return y, status


def _rk4_substep(y, w, d, p, h):
    k1 = _rhs(y, w, d, p)
    k2 = _rhs(y + 0.5 * h * k1, w, d, p)
    k3 = _rhs(y + 0.5 * h * k2, w, d, p)
    k4 = _rhs(y + h * k3, w, d, p)
    return y + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


_METHODS = {"sdirk2": _sdirk2_substep, "rk4": _rk4_substep}


def _check_step_options(Ts, substeps, method):
    if (
        not isinstance(Ts, numbers.Real)
        or isinstance(Ts, bool)
        or not math.isfinite(Ts)
        or Ts <= 0
    ):
        raise ValueError(f"Ts must be a positive finite number [s]; found {Ts!r}")
    if not isinstance(substeps, numbers.Integral) or isinstance(substeps, bool) or substeps < 1:
        raise ValueError(f"substeps must be a positive integer; found {substeps!r}")
    if method not in _METHODS:
        raise ValueError(f"method must be one of {sorted(_METHODS)}; found {method!r}")


def _check_halvings(max_halvings):
    if (not isinstance(max_halvings, numbers.Integral) or isinstance(max_halvings, bool)
            or not 0 <= max_halvings <= _MAX_HALVINGS_LIMIT):
        raise ValueError(
            f"max_halvings must be an integer in [0, {_MAX_HALVINGS_LIMIT}]; "
            f"found {max_halvings!r}"
        )
    return int(max_halvings)


_BACKENDS = ("auto", "numba", "numpy")


def _use_compiled(backend):
    """True for the compiled stepper; checks ``backend`` (ImportError, ValueError)."""
    if backend not in _BACKENDS:
        raise ValueError(
            f"backend must be one of 'auto', 'numba', 'numpy'; found {backend!r}"
        )
    if backend == "numpy":
        return False
    if _kernels.numba_available():
        return True
    if backend == "numba":
        raise ImportError("numba is not installed; install it with: pip install 'sftc[fast]'")
    return False


def _step_unchecked(x2, w, d, p, Ts, substeps, method, max_halvings=0, retries=None,
                    where="", S=None):
    """One sample for N runs (N, 4); ``retries`` (N,), if given, counts the halvings;
    ``where`` is added to the error messages; ``S`` (SDIRK2), see _sdirk2_adaptive."""
    h = Ts / substeps
    y = x2
    if method == "sdirk2":
        if retries is None:
            retries = np.zeros(x2.shape[0], np.int64)
        y, status = _sdirk2_adaptive(y, w, d, p, h, substeps, max_halvings, retries, S)
        bad = status != -1.0
        if bad.any():
            raise newton_failure(float(np.max(status[bad])), max_halvings, where)
    else:
        for _ in range(substeps):
            y = _rk4_substep(y, w, d, p, h)
    if not np.all(np.isfinite(y)):
        raise FloatingPointError(
            f"the {method} integration of the MMP model diverged (non-finite state{where}); "
            "increase substeps or check the inputs"
        )
    return y


_F64 = np.dtype(float)
_SUM = np.add.reduce


def _step_jacobian(x, w, d, p, Ts, substeps, max_halvings, compiled):
    """One SDIRK2 sample for N runs and its Jacobians in the state (internal; checked
    arrays x (N, 4), w, d (N,)): ``(states (N, 4), J (N, 4, 4), retries (N,),
    halvings)``, ``J[i] = d states[i] / d x[i]``, the tangent of the sub-steps taken
    (:func:`_sdirk2_tangent`), the compiled stepper's or the numpy reference's, the
    sub-step halvings per run and their sum."""
    retries = np.zeros(x.shape[0], np.int64)
    if compiled:
        y, J, halvings = _mmp_kernels.step(x, w, d, p._kernel_array, Ts, substeps,
                                           "sdirk2", max_halvings, retries, jacobian=True,
                                           total=True)
        return y, J, retries, halvings
    S = np.repeat(_EYE4[None], x.shape[0], axis=0)
    y = _step_unchecked(x, w, d, p, Ts, substeps, "sdirk2", max_halvings, retries, S=S)
    # back: s_i S[i, j] / s_j
    return y, S * np.swapaxes(_SCALE_RATIO, 1, 2), retries, int(retries.sum())


def _batch_arrays(x, w, d):
    """Whether x (N, 4), w and d (N,) are float arrays the stepper takes as they are."""
    n = x.shape[0] if type(x) is np.ndarray and x.ndim == 2 else -1
    return (n > 0 and x.shape[1] == 4 and x.dtype == _F64
            and type(w) is np.ndarray and w.dtype == _F64 and w.shape == (n,)
            and type(d) is np.ndarray and d.dtype == _F64 and d.shape == (n,))


def _step_batch(x, w, d, p, Ts, substeps, method, max_halvings):
    """``mmp_step(x, w, d, ..., return_retries=True)`` on a batch, for a caller whose
    options are checked already (a plant stepping with its own ``params``, ``Ts``,
    ``substeps``, ...; internal); the halvings summed over the runs (an int).

    The per-sample path of a closed loop: float arrays x (N, 4), w and d (N,) go to the
    compiled stepper directly, which checks that they are finite as it reads them
    (without numba: whose sum is finite, then every entry is); anything else, and
    non-finite values, through :func:`mmp_step` and its checks and errors. The same
    numbers either way.
    """
    if _batch_arrays(x, w, d):
        n = x.shape[0]
        retries = np.zeros(n, np.int64)
        if _kernels.numba_available():
            try:
                return _mmp_kernels.step(x, w, d, p._kernel_array, Ts, substeps, method,
                                         max_halvings, retries, total=True)
            except _mmp_kernels.NonFiniteInput:
                pass  # the checked path below names the input
        elif math.isfinite(_SUM(x, None) + _SUM(w) + _SUM(d)):
            y = _step_unchecked(x, w, d, p, Ts, substeps, method, max_halvings, retries)
            return y, int(retries.sum())
    y, retries = mmp_step(x, w, d, p, Ts, substeps, method, "auto", max_halvings,
                          return_retries=True)
    return y, int(np.sum(retries))


def mmp_step(x, omega, d=0.0, params=None, Ts=1e-3, substeps=DEFAULT_SUBSTEPS,
             method=DEFAULT_METHOD, backend="auto", max_halvings=DEFAULT_MAX_HALVINGS,
             return_retries=False):
    """Advance the physical model one sample Ts, inputs held (ZOH).

    For N runs at once: a compiled loop over the runs (numba, the ``fast``
    extra), or the numpy reference, vectorised across the runs.

    Parameters
    ----------
    x : array_like, shape (4,) or (N, 4)
        States at the start of the sample.
    omega, d : float or array_like, shape () or (N,)
        Pump speed [rad/s] and disturbance force [N], held over the sample.
    params : MMPParameters, optional
        Defaults to ``MMPParameters()``.
    Ts : float
        Sampling time [s].
    substeps : int
        Internal sub-steps per sample.
    method : {"sdirk2", "rk4"}
        ``"sdirk2"`` (default): the L-stable 2-stage SDIRK method of order 2;
        ``"rk4"``: classical explicit Runge-Kutta, for checks (it needs
        10 to 100 times more sub-steps to be stable, see Notes).
    backend : {"auto", "numba", "numpy"}
        ``"numba"``: the compiled per-run stepper
        (``sftc.plants.mmp._kernels``; per run and sample about 20 us for
        one run, 1 us in batches of 100 or more, 10 to 60 times less than the
        reference, parallel over runs from 256 runs); ``"numpy"``: the
        vectorised reference; ``"auto"`` (default): numba when it is
        installed. Both do the same arithmetic and agree to a few ulps per
        step (see Notes).
    max_halvings : int
        Step-size control of ``"sdirk2"``: a sub-step whose Newton iteration
        does not converge is retried with half the step, down to
        ``h / 2**max_halvings`` (``DEFAULT_MAX_HALVINGS`` = 10: 0.24 us at 4
        sub-steps); 0 turns it off. In ``[0, 30]``.
    return_retries : bool
        Also return the number of halvings (retries) of each run.

    Returns
    -------
    ndarray
        States at the end of the sample, same shape as ``x``.
    retries : ndarray of int, shape (N,), or int
        With ``return_retries``: the sub-steps halved per run (an int for
        ``x`` of shape (4,)).

    Raises
    ------
    ValueError
        On bad shapes, non-finite data, ``Ts <= 0``, ``substeps < 1`` or an
        unknown ``method`` or ``backend``.
    ImportError
        For ``backend="numba"`` when numba is not installed (``sftc[fast]``).
    FloatingPointError
        If the Newton iteration did not converge at the smallest sub-step or a
        state became non-finite (increase ``substeps`` or ``max_halvings``).

    Notes
    -----
    The pressure dynamics are stiff. A chamber line connected to the reservoir
    through an open check valve relaxes at ``beta_e G / V`` (``G`` the laminar
    conductance of (10)): 2.5e4 1/s at ``x_p`` = 20 mm and 1.5e5 1/s at 35 mm,
    where the rod chamber is small; the Stribeck slope of (3) at rest adds
    2.4e3 1/s, and the hydraulic mode is at ``omega_h`` = 935 rad/s. Explicit
    RK4 would need ``h < 2.8 / 1.5e5`` = 19 us. A Rosenbrock (linearly implicit)
    scheme was tried and rejected: it blows up when a valve opens within a
    sub-step, because its Jacobian is frozen at the start of the step.

    The scheme is Alexander's SDIRK2, ``gamma = 1 - 1/sqrt(2)``:

    .. math::

        Y_1 = y_n + \\gamma h f(Y_1), \\qquad
        y_{n+1} = Y_2 = y_n + (1 - \\gamma) h f(Y_1) + \\gamma h f(Y_2),

    L-stable and stiffly accurate. Each stage is solved by simplified Newton
    (tolerance 1e-8 in units of 1 cm, 0.1 m/s, 1 MPa, 1 MPa), started from a
    linearly implicit Euler guess; the Jacobian comes from forward differences
    of :func:`mmp_rhs` and is refreshed when the iteration slows down (a valve
    switching). About 2.3 evaluations of ``f`` and 1 Jacobian per sub-step.
    Each run stops and refreshes on its own updates, so that a run's result
    does not depend on the other runs of the batch, and the compiled stepper,
    which loops over the runs, takes the same decisions: the two backends
    differ only by the rounding of ``exp``, ``tanh``, the 4 x 4 inverse and
    the order of a 4-term sum (a few ulps a step).

    The default 4 sub-steps (``h`` = 250 us, ``omega_h h`` = 0.23) were chosen
    from measurements against LSODA (``rtol`` 1e-10): for a +-30 rad/s pump
    reversal (a 60 rad/s jump in one sample, the harshest case tried) the
    largest errors over 0.5 s are 3.9e-7 m, 1.7 kPa at 4 sub-steps, 3.6e-8 m,
    120 Pa at 8, 3.7e-6 m, 14 kPa at 2. For a smooth pump-speed profile they
    are about 1e-8 m and 0.1 kPa. The sub-step can be halved without other
    change; the errors fall about 4 times (order 2), less across valve kinks.

    Step-size control: the simplified Newton iteration may not converge in 8
    iterations when the state changes violently within a sub-step (a pump
    reversal from rest at full speed, an impact on an end stop, a load beyond
    the relief force). The run then retries that piece of the sub-step as two
    halves, recursively, down to ``h / 2**max_halvings``, and goes on with the
    longer step once both halves are done (the step grows back at the
    boundaries of the longer steps); only a failure at the smallest step
    raises. Each run takes its own decisions (the numpy reference iterates the
    failing runs alone), so that the two backends stay equal and a run's
    numbers do not depend on its batch. A sample without retries is computed
    exactly as without step-size control.

    Examples
    --------
    >>> x = np.zeros((3, 4))
    >>> for k in range(100):                      # 0.1 s at three pump speeds
    ...     x = mmp_step(x, np.array([-20.0, 0.0, 20.0]))
    >>> x.shape, [int(np.sign(v)) for v in x[:, 0]]
    ((3, 4), [-1, 0, 1])
    >>> x, retries = mmp_step(x, 0.0, return_retries=True)   # no sub-step halved
    >>> retries.tolist()
    [0, 0, 0]
    """
    p = _check_params(params)
    _check_step_options(Ts, substeps, method)
    max_halvings = _check_halvings(max_halvings)
    compiled = _use_compiled(backend)
    if not isinstance(return_retries, (bool, np.bool_)):
        raise TypeError(f"return_retries must be True or False; found {return_retries!r}")
    xa = _as_states(x)
    w = _as_inputs(omega, "omega", xa)
    dd = _as_inputs(d, "d", xa)
    x2 = np.atleast_2d(xa)
    retries = np.zeros(x2.shape[0], np.int64)
    if compiled:
        y = _mmp_kernels.step(x2, np.atleast_1d(w), np.atleast_1d(dd), p._kernel_array,
                              Ts, substeps, method, max_halvings, retries)
    else:
        y = _step_unchecked(x2, np.atleast_1d(w), np.atleast_1d(dd), p, Ts, substeps,
                            method, max_halvings, retries)
    if xa.ndim == 1:
        y, retries = y[0], int(retries[0])
    return (y, retries) if return_retries else y


class MMPDiscrete:
    """Fixed-step discrete-time MMP plant at Ts, vectorised over runs.

    A thin holder of the options of :func:`mmp_step` with a batch simulator.

    Parameters
    ----------
    params : MMPParameters, optional
        Defaults to ``MMPParameters()``.
    Ts : float
        Sampling time [s].
    substeps : int
        Internal sub-steps per sample.
    method : {"sdirk2", "rk4"}
        Sub-step scheme, see :func:`mmp_step`.
    backend : {"auto", "numba", "numpy"}
        Compiled or numpy stepper, see :func:`mmp_step`; with numba,
        :meth:`simulate` runs the whole time loop compiled.
    max_halvings : int
        Step-size control, see :func:`mmp_step`.

    Attributes
    ----------
    params, Ts, substeps, method, backend, max_halvings
        As given.
    retries : int
        Sub-steps halved by the step-size control in :meth:`step` and
        :meth:`simulate` since construction, over all runs.
    dt : float
        Same as ``Ts`` (python-control's name).

    Examples
    --------
    >>> plant = MMPDiscrete()
    >>> resp = plant.simulate(np.zeros(4), omega=np.full(200, 20.0))
    >>> resp.states.shape, round(float(resp.states[0, -1]) * 1e3, 1)   # x_p [mm]
    ((4, 200), 1.7)
    >>> plant.retries                             # sub-steps halved so far
    0
    >>> from sftc.plants.mmp import mmp_equilibrium
    >>> x0, _ = mmp_equilibrium(position=1.5e-3)  # at rest, then full speed reversed
    >>> resp = plant.simulate(x0, np.full(50, -plant.params.omega_max))
    >>> plant.retries > 0
    True
    """

    def __init__(self, params=None, Ts=1e-3, substeps=DEFAULT_SUBSTEPS, method=DEFAULT_METHOD,
                 backend="auto", max_halvings=DEFAULT_MAX_HALVINGS):
        self.params = _check_params(params)
        _check_step_options(Ts, substeps, method)
        self.max_halvings = _check_halvings(max_halvings)
        _use_compiled(backend)  # check it now; numba is looked for at each call
        self.Ts = float(Ts)
        self.substeps = int(substeps)
        self.method = method
        self.backend = backend
        self.retries = 0

    @property
    def dt(self):
        """Sampling time ``Ts`` [s] (as ``control`` systems name it).

        Examples
        --------
        >>> MMPDiscrete().dt
        0.001
        """
        return self.Ts

    def __repr__(self):
        return (
            f"MMPDiscrete(Ts={self.Ts!r}, substeps={self.substeps!r}, "
            f"method={self.method!r}, backend={self.backend!r}, "
            f"max_halvings={self.max_halvings!r})"
        )

    def step(self, x, omega, d=0.0):
        """Advance one sample; see :func:`mmp_step`.

        Examples
        --------
        >>> MMPDiscrete().step(np.zeros(4), 10.0).shape
        (4,)
        """
        y, r = mmp_step(x, omega, d, self.params, self.Ts, self.substeps, self.method,
                        self.backend, self.max_halvings, return_retries=True)
        self.retries += int(np.sum(r))
        return y

    def simulate(self, initial_state, omega, d=0.0, outputs=("position",)):
        """Simulate with inputs held over each sample (ZOH).

        Parameters
        ----------
        initial_state : array_like, shape (4,) or (N, 4)
            Initial states of one run or of N runs.
        omega : array_like, shape (T,) or (N, T)
            Pump speed at each sample [rad/s]; (T,) is shared by all runs.
        d : float or array_like, shape (T,) or (N, T)
            Disturbance force [N].
        outputs : sequence of str
            Outputs to report, as in :func:`mmp_physical_model`.

        Returns
        -------
        control.TimeResponseData
            ``time`` of length T (``k Ts``); ``states`` (4, T), or (4, N, T) for N
            runs; ``outputs`` and ``inputs`` alike. As in python-control, the
            state at sample k+1 follows from the input at sample k, and the last
            input sample is not used.

        Examples
        --------
        >>> r = MMPDiscrete().simulate(np.zeros((2, 4)), np.zeros((2, 5)))
        >>> r.states.shape
        (4, 2, 5)
        """
        import control

        outputs = _check_outputs(outputs)
        x0 = _as_states(initial_state, "initial_state")
        batch = x0.ndim == 2
        n = x0.shape[0] if batch else 1
        U = []
        for label, value in (("omega", omega), ("d", d)):
            try:
                arr = np.asarray(value, dtype=float)
            except (TypeError, ValueError):
                raise TypeError(f"{label} must be an array of numbers") from None
            U.append(arr)
        T = next((a.shape[-1] for a in U if a.ndim > 0), None)
        if T is None or T < 1:
            raise ValueError(
                "omega must have shape (T,) or (N, T) with T >= 1; "
                f"found shape {U[0].shape}"
            )
        full = []
        for label, arr in zip(INPUT_NAMES, U):
            if arr.ndim == 0:
                arr = np.full((n, T), float(arr))
            elif arr.shape == (T,):
                arr = np.broadcast_to(arr, (n, T))
            elif not (batch and arr.shape == (n, T)):
                want = f"(T,) or ({n}, T)" if batch else "(T,)"
                raise ValueError(
                    f"{label} must have shape {want} with T = {T}; found shape {arr.shape}"
                )
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"{label} must be finite; found non-finite entries")
            full.append(np.asarray(arr, dtype=float))
        W, D = full
        if _use_compiled(self.backend):
            X, retries = _mmp_kernels.simulate(np.atleast_2d(x0), W, D,
                                               self.params._kernel_array, self.Ts,
                                               self.substeps, self.method, self.max_halvings)
        else:
            X = np.empty((n, 4, T))
            y = np.atleast_2d(x0).copy()
            X[:, :, 0] = y
            retries = np.zeros(n, np.int64)
            for k in range(T - 1):
                y = _step_unchecked(y, W[:, k], D[:, k], self.params, self.Ts,
                                    self.substeps, self.method, self.max_halvings, retries,
                                    f" at sample {k}")
                X[:, :, k + 1] = y
        self.retries += int(retries.sum())
        idx = [OUTPUT_NAMES[o] for o in outputs]
        states = X.transpose(1, 0, 2)  # [signal, trace, time]
        inputs = np.stack([W, D])
        outs = _measured(X.transpose(0, 2, 1), self.params).transpose(2, 0, 1)[idx]
        if not batch:
            states, inputs, outs = states[:, 0], inputs[:, 0], outs[:, 0]
        return control.TimeResponseData(
            np.arange(T) * self.Ts,
            outs,
            states=states,
            inputs=inputs,
            output_labels=list(outputs),
            state_labels=list(STATE_NAMES),
            input_labels=list(INPUT_NAMES),
            multi_trace=batch,
            sysname="mmp",
            title=f"MMP physical model (fixed-step {self.method})",
        )
