"""Compiled inner loops (numba, the optional ``fast`` extra), with the numpy reference.

Only loops live here; the public functions (:func:`sftc.simulate.simulate_closed_loop`,
:meth:`sftc.UnknownInputObserver.estimate`) choose the compiled path when numba is
installed and the case is supported, and otherwise run their numpy reference loops,
which give the same numbers to rounding (the tests check 1e-9).

The compiled functions are cached on disk in sftc's per-user cache directory
(:mod:`sftc._cache`), so the compilation cost (about a second) is paid once per machine,
sftc version and numba version.
"""

import numpy as np

_NUMBA = None


def numba_available():
    """True when numba can be imported (the ``fast`` extra)."""
    global _NUMBA
    if _NUMBA is None:
        try:
            import numba  # noqa: F401

            _NUMBA = True
        except ImportError:
            _NUMBA = False
    return _NUMBA


_COMPILED = {}


def prange(*args):
    """``range`` in the reference Python; numba's ``prange`` when compiled."""
    return range(*args)


def _compile(name):
    """``name`` compiled (serial: ``prange`` runs as ``range``).

    Only serial kernels are compiled from this module: numba's on-disk cache does not
    key on ``parallel=``, so a function compiled both ways would load whichever variant
    was cached first. Parallel variants come from :func:`specialized`, whose generated
    source differs (and so does its cache file).
    """
    if name in _COMPILED:
        return _COMPILED[name]
    import numba

    from ._cache import njit

    globals()["prange"] = numba.prange  # resolved by numba when it compiles the kernel
    fn = njit(_PY[name], fastmath=False)
    _COMPILED[name] = fn
    return fn


def get(name):
    """The compiled kernel ``name`` (raises ImportError without numba)."""
    if not numba_available():
        raise ImportError("numba is not installed; install it with: pip install 'sftc[fast]'")
    return _compile(name)


# the selectors of closed_loop_linear: computed in the generic kernel from this line to
# the block's end, constants (tuples) in a specialized one (a constant index: the selected
# entry stays in a register)
_SEL_START = "    csel, rsel, fsel = np.full(p, -1), np.full(p, -1), np.full(p, -1)\n"
_SEL_END = "                sel[r] = -1\n"


def selectors(*matrices):
    """For each matrix, per row the column of its one entry 1 when every other entry is 0,
    else -1 (the ``sel=`` constants of ``closed_loop_linear``)."""
    out = []
    for M in matrices:
        rows = []
        for row in np.asarray(M).tolist():
            ones = [a for a, v in enumerate(row) if v == 1.0]
            zeros = sum(v == 0.0 for v in row)
            rows.append(ones[0] if len(ones) == 1 and zeros == len(row) - 1 else -1)
        out.append(tuple(rows))
    return tuple(out)


_DIM_LINES = {
    "closed_loop_linear": {"n": "    n = A.shape[0]\n", "p": "    p = C.shape[0]\n",
                           "q": "    q = Fs.shape[1]\n", "nb": "    nb = SA.shape[0]\n",
                           "qo": "    qo = Fo.shape[1]\n", "nl": "    nl = loops.shape[0]\n",
                           "held": "    held = hold > 0\n",
                           "noise": "    noise = V.shape[2] > 1\n",
                           "fb0": "    fb0 = fb[0]\n", "lim0": "    lim0 = has_limits[0]\n",
                           "uop0": "    uop0 = u_op[0]\n",
                           "sel": _SEL_START,
                           "rec": "    r_pos, r_meas, r_comp, r_fb, r_xh, r_sh, r_res, r_al, "
                                  "r_u, r_x, r_on = (\n        rec[0], rec[1], rec[2], "
                                  "rec[3], rec[4], rec[5], rec[6], rec[7], rec[8], rec[9],\n"
                                  "        rec[10])\n"},
}


def specialized(name, parallel=False, **dims):
    """Kernel ``name`` compiled for fixed dimensions (loops with constant trip counts,
    which the compiler unrolls: about 3x faster than the generic kernel on the paper's
    sizes) and, for ``rec=`` (a tuple of flags), a fixed set of recorded outputs (no
    branch per output and step). The source is generated into
    :func:`sftc._cache.kernel_source_dir` so that numba's on-disk cache works; falls back
    to the generic kernel when that directory is not writable."""
    key = (name, parallel, *dims.items())  # per call site's keyword order: no sort per call
    fn = _COMPILED.get(key)
    if fn is not None:
        return fn
    import hashlib
    import importlib.util
    import inspect
    import os

    import numba

    from ._cache import kernel_source_dir

    src = inspect.getsource(_PY[name])
    if "sel" in dims:  # the whole block that computes the selectors
        start = src.index(_SEL_START)
        src = src[:start] + _SEL_START + src[src.index(_SEL_END, start) + len(_SEL_END):]
    for dim, line in _DIM_LINES[name].items():
        if dim in dims:
            if line not in src:
                raise RuntimeError(f"kernel {name}: dimension line for {dim!r} not found")
            value = dims[dim]
            if dim == "sel":  # one assignment each: numba's parfor analysis fails on
                # the unpacking of a tuple of tuples (numba 0.6x, IndexError)
                const = "".join(f"    {v} = {tup!r}\n"
                                for v, tup in zip(("csel", "rsel", "fsel"), value))
            elif isinstance(value, tuple):  # flags (which outputs are recorded): the
                # line's unpacking
                const = line.split("=")[0] + "= " + repr(value) + "\n"
            elif isinstance(value, float):  # repr round-trips (and keeps a zero's sign)
                const = f"    {dim} = {value!r}\n"
            else:
                const = f"    {dim} = {int(value)}\n"
            src = src.replace(line, const)
    # error_model="numpy": a division by zero gives inf, as in numpy, instead of a
    # branch per division that raises (the loop divides by dt > 0 at every step)
    header = ("import numpy as np\nimport numba\nfrom numba import prange\n\n\n"
              f"@numba.njit(cache=True, fastmath=False, error_model='numpy', "
              f"parallel={parallel})\n")
    text = header + src
    digest = hashlib.sha1((text + numba.__version__).encode()).hexdigest()[:16]
    fname = f"sftc_{name}_{digest}"
    try:
        where = kernel_source_dir()
        os.makedirs(where, exist_ok=True)
        path = os.path.join(where, fname + ".py")
        if not os.path.exists(path):
            tmp = path + f".{os.getpid()}.tmp"
            with open(tmp, "w") as fh:
                fh.write(text)
            os.replace(tmp, path)  # atomic: concurrent processes see a whole file
        import sys

        spec = importlib.util.spec_from_file_location(fname, path)
        mod = importlib.util.module_from_spec(spec)
        # registered before it runs: numba's cache rebuilds the function's environment
        # by importing its module by name
        sys.modules[fname] = mod
        spec.loader.exec_module(mod)
        fn = getattr(mod, _PY[name].__name__)
    except OSError:  # no writable cache directory: the generic serial kernel
        fn = _compile(name)
    _COMPILED[key] = fn
    return fn


def _uio_record(SA, L1, Cb, SB, L, Yeff, U, z0, Z):
    """z_{k+1} = (Sigma A z_k - L1 C_bar z_k) + SB u_k + L y_k; Z[:, k] = z_k (eq 19)."""
    nb = SA.shape[0]
    p = Cb.shape[0]
    T = Yeff.shape[1]
    z = z0.copy()
    zn = np.empty(nb)
    cz = np.empty(p)
    for k in range(T):
        for i in range(nb):
            Z[i, k] = z[i]
        for r in range(p):
            acc = 0.0
            for j in range(nb):
                acc += Cb[r, j] * z[j]
            cz[r] = acc
        for i in range(nb):
            acc = 0.0
            for j in range(nb):
                acc += SA[i, j] * z[j]
            for r in range(p):
                acc -= L1[i, r] * cz[r]
            for j in range(SB.shape[1]):
                acc += SB[i, j] * U[j, k]
            for j in range(L.shape[1]):
                acc += L[i, j] * Yeff[j, k]
            zn[i] = acc
        for i in range(nb):
            z[i] = zn[i]


def _closed_loop_linear(A, B, C, Dd, Fs, SA, L1, Cb, H, L, SB, Fo, Cres, thr, loops, dt,
                        R, S, Dist, V, X0, Z0, z_exact, mask, hold, pidx, rec, pos, meas,
                        comp, fbk, xh, sh, res, alarm, ctrl, states, compensating, t, chk):
    """Linear plant + linear UIO + compensation (56) + PIDs, runs in parallel.

    Same arithmetic as the numpy loop of :func:`sftc.simulate.simulate_closed_loop`
    (y_op = 0 for a linear plant); ``Cres`` is the residual's prediction matrix acting
    on the augmented estimate ([C, 0] for the fault residual, C_bar for (55)).
    ``nl`` loops, one row of ``loops`` each, ``(Kp, Ki, Kd, has_limits, lo, hi, fb,
    u_op)``: PID ``l`` drives the plant input of column ``l`` of ``B`` (the controlled
    inputs' columns) from ``yc[fb]`` and ``R[:, l]``; the observer gets ``u - u_op``
    through the columns of ``SB`` (one packed argument: a compiled call's dispatch cost
    grows with the number of arguments). ``R``, ``fbk`` and ``ctrl`` have a
    loop axis (N, nl, T). The switch keeps compensation on ``hold`` samples after the
    last alarm (``SensorFaultCompensator.switch``): one countdown per run.
    Inputs ``R``, ``S``, ``Dist``, ``V`` may have a leading run axis of length 1
    (broadcast to every run); ``V`` with a time axis of length 1 means no noise.
    ``rec`` flags which outputs are recorded, in the order of the output arrays; an
    output that is not recorded may be a dummy array. ``z_exact``: the observer starts
    at the true state and zero fault (``observer_initial="exact"``), ``z_0 = [x_0; 0] -
    H y_0`` from the first measurement, computed here (``Z0`` is then not read);
    otherwise ``Z0`` holds ``z_0``.

    The input checks that cost a pass over every sample are made here and decided by
    the caller afterwards: the spacing of ``t`` in one pass before the time loop (run 0),
    each value of ``R``, ``S``, ``Dist`` and ``V`` where the time loop reads it (one
    subtraction, comparison and integer add off the loop's critical path: about 0.7 ns
    per step on the paper loop, against about 2 ns for a separate pass over each input
    row before the time loop, which an and-reduction of booleans made; measured against
    the numba reference of ``benchmarks/speed.py``). Run ``i`` writes to ``chk[i]`` five
    flags, 1 where a check failed: (0) a step of ``t`` differs from its first by more
    than 1e-6 of it or is not finite (run 0 only), (1-4) a value of ``R``, ``S``,
    ``Dist`` or ``V`` it read is not finite. Returns the number of flags set: when it is
    not 0 the caller makes the checks again in numpy for their messages
    (``sftc._closed_loop.check_deferred``).

    Why one long function: numba compiles it as one kernel, and each time step's six
    stages (measure, correct (19), residual and alarm (55)-(56), compensate, PIDs, advance
    plant and observer) are written out inline over the run index so that every
    intermediate stays in registers or a per-thread scratch row; a call per stage would
    cost a function boundary per stage, run and sample (the loop's whole budget is a few
    tens of ns per run-step, ``benchmarks/speed.py``). It is checked line for line
    against the numpy loop (``tests/test_fast.py``: every signal to 1e-9, alarms equal).
    """
    N = X0.shape[0]
    T = R.shape[2]
    n = A.shape[0]
    p = C.shape[0]
    q = Fs.shape[1]
    nb = SA.shape[0]
    qo = Fo.shape[1]
    nl = loops.shape[0]
    held = hold > 0
    nm = nb - qo
    noise = V.shape[2] > 1
    Kp, Ki, Kd, lo, hi, u_op = (loops[:, 0], loops[:, 1], loops[:, 2], loops[:, 4],
                                loops[:, 5], loops[:, 7])
    has_limits = np.empty(nl, np.bool_)
    fb = np.empty(nl, np.int64)
    for c in range(nl):
        has_limits[c] = loops[c, 3] != 0.0
        fb[c] = int(loops[c, 6])
    # loop 0's settings as scalars; its feedback index, whether it has limits and a zero
    # operating point are constants of a specialized kernel (fb0=, lim0=, uop0=)
    fb0 = fb[0]
    lim0 = has_limits[0]
    uop0 = u_op[0]
    Kp0, Ki0, Kd0, lo0, hi0 = Kp[0], Ki[0], Kd[0], lo[0], hi[0]
    r_pos, r_meas, r_comp, r_fb, r_xh, r_sh, r_res, r_al, r_u, r_x, r_on = (
        rec[0], rec[1], rec[2], rec[3], rec[4], rec[5], rec[6], rec[7], rec[8], rec[9],
        rec[10])
    # a row of C that selects one state (one entry 1, the others 0) is read directly:
    # the same number as the product for a finite state (but for the sign of a zero), and
    # the measurement is on the loop's critical path (x -> y -> u -> x); the same for the
    # residual's rows (Cres = [C, 0] for the fault residual: fewer dependent operations on
    # y -> xhat -> r -> u) and the compensation's (Fo, on y -> xhat -> yc -> u)
    csel, rsel, fsel = np.full(p, -1), np.full(p, -1), np.full(p, -1)
    for M, sel in ((C, csel), (Cres, rsel), (Fo, fsel)):
        m = M.shape[1]
        for r in range(p):
            ones = 0
            zeros = 0
            for a in range(m):
                if M[r, a] == 1.0:
                    ones += 1
                    sel[r] = a
                elif M[r, a] == 0.0:
                    zeros += 1
            if ones != 1 or zeros != m - 1:
                sel[r] = -1
    for i in prange(N):
        iR = i * int(R.shape[0] > 1)  # 0 when broadcast over runs
        iS = i * int(S.shape[0] > 1)
        iD = i * int(Dist.shape[0] > 1)
        iV = i * int(V.shape[0] > 1)
        cz = np.empty(p)
        x = np.empty(n)
        xn = np.empty(n)
        z = np.empty(nb)
        zn = np.empty(nb)
        y = np.empty(p)
        r_k = np.empty(p)
        xhat = np.empty(nb)
        yc = np.empty(p)
        I = np.zeros(nl)  # the PIDs' integrals, last errors, outputs (loops 1, ...)
        e_prev = np.zeros(nl)
        u = np.empty(nl)
        uo = np.empty(nl)
        I0 = 0.0  # loop 0's
        ep0 = 0.0
        for a in range(n):
            x[a] = X0[i, a]
        if not z_exact:
            for a in range(nb):
                z[a] = Z0[i, a]
        left = 0  # samples of hold left
        # 0. the checks of the inputs (see the docstring): run 0 checks t in one pass
        #    before the time loop; the inputs are checked where the time loop reads them,
        #    each value v as (v - v) != 0 (exactly when v is not finite), counted
        nbad = 0
        if i == 0 and T > 1:
            dt0 = t[1] - t[0]
            tol = 1e-6 * dt0
            for k in range(T - 1):
                step = t[k + 1] - t[k]
                nbad += not ((step - dt0 <= tol) & (dt0 - step <= tol))
        chk[i, 0] = nbad != 0
        nR = 0  # the non-finite values of R, S, Dist, V read
        nS = 0
        nD = 0
        nV = 0
        on_i = mask[i]  # read once per run, not per step
        # y[fb] and yc[fb] as scalars: the feedback path, which is the loop's critical
        # path, makes no round trip through memory (read from the array after a store to
        # another array, whose addresses the compiler cannot tell apart, y[fb] costs a
        # store-to-load forwarding: about 1 ns per step against the numba reference)
        yfb = 0.0
        ycfb = 0.0
        for k in range(T):
            # 1. measurement (C x + Fs s) + v, the numpy loop's order
            for r in range(p):
                j0 = csel[r]
                if j0 >= 0:
                    acc = x[j0]
                else:
                    acc = C[r, 0] * x[0]
                    for a in range(1, n):
                        acc += C[r, a] * x[a]
                for j in range(q):
                    sv = S[iS, j, k]
                    nS += (sv - sv) != 0.0
                    acc += Fs[r, j] * sv
                if noise:
                    vv = V[iV, r, k]
                    nV += (vv - vv) != 0.0
                    acc += vv
                y[r] = acc
                if r == fb0:
                    yfb = acc
            if k == 0 and z_exact:  # z_0 = xbar_0 - H y_0, UnknownInputObserver.batch_start
                for a in range(nb):
                    acc = 0.0
                    for r in range(p):
                        acc += H[a, r] * y[r]
                    z[a] = (x[a] if a < nm else 0.0) - acc
            # 2. estimate (19)
            for a in range(nb):
                acc = z[a]
                for r in range(p):
                    acc += H[a, r] * (yfb if r == fb0 else y[r])
                xhat[a] = acc
            # 3. residual and alarm
            rmax = 0.0
            for r in range(p):
                j0 = rsel[r]
                if j0 >= 0:
                    acc = (yfb if r == fb0 else y[r]) - xhat[j0]
                else:
                    acc = y[r]
                    for a in range(nb):
                        acc -= Cres[r, a] * xhat[a]
                r_k[r] = acc
                if abs(acc) > rmax:
                    rmax = abs(acc)
            on = rmax > thr
            # 4. compensation (56), on while the alarm is or hold is left
            if held:
                act = (on or left > 0) and on_i
                if on:
                    left = hold
                elif left > 0:
                    left -= 1
            else:
                act = on and on_i
            for r in range(p):
                corr = 0.0
                if act:
                    j0 = fsel[r]
                    if j0 >= 0:
                        corr = xhat[nm + j0]
                    else:
                        for j in range(qo):
                            corr += Fo[r, j] * xhat[nm + j]
                if r == fb0:
                    ycfb = yfb - corr
                    yc[r] = ycfb
                else:
                    yc[r] = y[r] - corr
            # the stores of what steps 1-2 give, here, before the arithmetic that follows
            # (at the step's end they cost about 1 ns per step more against the numba
            # reference of benchmarks/speed.py)
            if r_pos:
                pos[i, k] = x[pidx]
            if r_x:
                for a in range(n):
                    states[i, a, k] = x[a]
            if r_xh:
                for a in range(nm):
                    xh[i, a, k] = xhat[a]
            if r_sh:
                for j in range(qo):
                    sh[i, j, k] = xhat[nm + j]
            # 5. PIDs (sftc.pid: backward Euler I, backward difference D, e_{-1} = e_0);
            #    loop 0's state in scalars (the critical path y -> u -> x), the others'
            #    in arrays
            rv = R[iR, 0, k]
            nR += (rv - rv) != 0.0
            e = rv - ycfb
            if k == 0:
                ep0 = e
            pterm = Kp0 * e
            dterm = Kd0 * (e - ep0) / dt
            inc = Ki0 * dt * e
            icand = I0 + inc
            v = pterm + icand + dterm
            if lim0:
                freeze = (v > hi0 and inc > 0) or (v < lo0 and inc < 0)
                inew = I0 if freeze else icand
                u0 = pterm + inew + dterm
                if u0 > hi0:
                    u0 = hi0
                elif u0 < lo0:
                    u0 = lo0
            else:
                inew = icand
                u0 = v
            I0 = inew
            ep0 = e
            uo0 = u0 - uop0
            for c in range(1, nl):
                rv = R[iR, c, k]
                nR += (rv - rv) != 0.0
                e = rv - yc[fb[c]]
                if k == 0:
                    e_prev[c] = e
                pterm = Kp[c] * e
                dterm = Kd[c] * (e - e_prev[c]) / dt
                inc = Ki[c] * dt * e
                icand = I[c] + inc
                v = pterm + icand + dterm
                if has_limits[c]:
                    freeze = (v > hi[c] and inc > 0) or (v < lo[c] and inc < 0)
                    inew = I[c] if freeze else icand
                    uc = pterm + inew + dterm
                    if uc > hi[c]:
                        uc = hi[c]
                    elif uc < lo[c]:
                        uc = lo[c]
                else:
                    inew = icand
                    uc = v
                I[c] = inew
                e_prev[c] = e
                u[c] = uc
                uo[c] = uc - u_op[c]
            # 6. observer and plant updates; F z = Sigma A z - L1 (C_bar z), as in
            #    UnknownInputObserver.batch_advance
            for r in range(p):
                acc = 0.0
                for b in range(nb):
                    acc += Cb[r, b] * z[b]
                cz[r] = acc
            for a in range(nb):
                acc = 0.0
                for b in range(nb):
                    acc += SA[a, b] * z[b]
                for r in range(p):
                    acc -= L1[a, r] * cz[r]
                su = SB[a, 0] * uo0
                for c in range(1, nl):
                    su += SB[a, c] * uo[c]
                acc += su
                for r in range(p):
                    acc += L[a, r] * (yfb if r == fb0 else y[r])
                zn[a] = acc
            dv = Dist[iD, k]
            nD += (dv - dv) != 0.0
            for a in range(n):
                acc = A[a, 0] * x[0]  # (A x + B u) + W d, the numpy loop's order
                for b in range(1, n):
                    acc += A[a, b] * x[b]
                bu = B[a, 0] * u0
                for c in range(1, nl):
                    bu += B[a, c] * u[c]
                xn[a] = (acc + bu) + Dd[a, 0] * dv
            # 7. record the rest (after the arithmetic of the step)
            for r in range(p):
                if r_meas:
                    meas[i, r, k] = y[r]
                if r_res:
                    res[i, r, k] = r_k[r]
                if r_comp:
                    comp[i, r, k] = yc[r]
            if r_fb:
                for c in range(nl):
                    fbk[i, c, k] = yc[fb[c]]
            if r_al:
                alarm[i, k] = on
            if r_on:
                compensating[i, k] = act
            if r_u:
                ctrl[i, 0, k] = u0
                for c in range(1, nl):
                    ctrl[i, c, k] = u[c]
            z, zn = zn, z  # swap the buffers instead of copying
            x, xn = xn, x
        chk[i, 1] = nR != 0
        chk[i, 2] = nS != 0
        chk[i, 3] = nD != 0
        chk[i, 4] = nV != 0
    bad = 0
    for i in range(N):
        for c in range(5):
            bad += chk[i, c] != 0.0
    return bad


def step_pack(H, SA, L1, Cb, SB, L, D):
    """The constants of :func:`_uio_step` in one flat array (header: nz, p, p1, m).

    One argument instead of seven: a compiled call's dispatch cost grows with the
    number of arguments, and ``step`` is called once per sample.
    """
    nz, p = H.shape
    p1, m = Cb.shape[0], SB.shape[1]
    return np.concatenate([np.array([nz, p, p1, m], float)]
                          + [np.ascontiguousarray(M, float).ravel()
                             for M in (H, SA, L1, Cb, SB, L, D)])


def _uio_step(P, z, y, u):
    """One sample of the UIO (19) from the packed constants of :func:`step_pack`.

    Returns ``[xhat_k; z_{k+1}]`` (2 nz), or an empty array when ``y`` or ``u`` has the
    wrong length or a non-finite entry (the caller then takes its checking path, which
    raises or applies its ``nan_policy``). ``F z`` is evaluated as
    ``Sigma A z - L1 (C z)``, as in :meth:`sftc.UnknownInputObserver.batch_advance`.
    """
    nz = int(P[0])
    p = int(P[1])
    p1 = int(P[2])
    m = int(P[3])
    if z.shape[0] != nz or y.shape[0] != p or u.shape[0] != m:
        return np.empty(0)
    for j in range(p):
        if not np.isfinite(y[j]):
            return np.empty(0)
    for j in range(m):
        if not np.isfinite(u[j]):
            return np.empty(0)
    oH = 4
    oSA = oH + nz * p
    oL1 = oSA + nz * nz
    oC = oL1 + nz * p1
    oSB = oC + p1 * nz
    oL = oSB + nz * m
    oD = oL + nz * p
    ye = np.empty(p)
    for j in range(p):  # y - D u
        acc = y[j]
        for a in range(m):
            acc -= P[oD + j * m + a] * u[a]
        ye[j] = acc
    out = np.empty(2 * nz)
    for i in range(nz):  # xhat_k = z_k + H y_k, (19) second line
        acc = z[i]
        for j in range(p):
            acc += P[oH + i * p + j] * ye[j]
        out[i] = acc
    cz = np.empty(p1)
    for r in range(p1):
        acc = 0.0
        for b in range(nz):
            acc += P[oC + r * nz + b] * z[b]
        cz[r] = acc
    for i in range(nz):  # z_{k+1} = (Sigma A z - L1 C z) + Sigma B u + L y, (19)
        acc = 0.0
        for b in range(nz):
            acc += P[oSA + i * nz + b] * z[b]
        acc1 = 0.0
        for r in range(p1):
            acc1 += P[oL1 + i * p1 + r] * cz[r]
        acc = acc - acc1
        acc2 = 0.0
        for a in range(m):
            acc2 += P[oSB + i * m + a] * u[a]
        acc3 = 0.0
        for j in range(p):
            acc3 += P[oL + i * p + j] * ye[j]
        out[nz + i] = (acc + acc2) + acc3
    return out


_PY = {"uio_record": _uio_record, "closed_loop_linear": _closed_loop_linear,
       "uio_step": _uio_step}
