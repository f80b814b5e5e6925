"""Argument checking shared by every public entry point (internal).

Every check raises at the boundary with a message that names the argument and gives the
expected and the found value, so nothing fails later with a bare numpy traceback.
"""

import math
import numbers

import numpy as np


def as_matrix(name, value, shape=None, *, allow_empty=False):
    """Return ``value`` as a finite 2-D float array, checking its shape.

    ``shape`` is a pair whose entries are ints or ``None`` (any size). 1-D input is
    accepted as a column when ``shape[1] == 1``, as a row when ``shape[0] == 1``, and as
    a column otherwise when the row count matches.
    """
    if type(value) is np.ndarray and value.dtype == np.float64:
        arr = value  # the common case, without asarray's dispatch
    else:
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise TypeError(
                f"{name} must be a real matrix (array-like of numbers); "
                f"found {type(value).__name__}"
            ) from None
    if arr.ndim != 2:
        if arr.ndim == 0:
            arr = arr.reshape(1, 1)
        elif arr.ndim == 1:
            if shape is not None and shape[0] == 1 and shape[1] != 1:
                arr = arr.reshape(1, -1)
            else:
                arr = arr.reshape(-1, 1)
        else:
            raise ValueError(f"{name} must be 2-D; found an array with {arr.ndim} dimensions")
    if shape is not None:
        exp = tuple("any" if s is None else s for s in shape)
        for found, want in zip(arr.shape, shape):
            if want is not None and found != want:
                raise ValueError(
                    f"{name} has the wrong shape: expected {exp[0]} x {exp[1]}, "
                    f"found {arr.shape[0]} x {arr.shape[1]}"
                )
    if arr.size == 0 and not allow_empty:
        raise ValueError(f"{name} is empty; found shape {arr.shape}")
    if not np.isfinite(arr).all():
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise ValueError(
            f"{name} must have finite entries; found {arr[tuple(bad)]} at index "
            f"{tuple(int(i) for i in bad)}"
        )
    return arr


def as_vector(name, value, size=None):
    """Return ``value`` as a finite 1-D float array of length ``size``."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(
            f"{name} must be a real vector; found {type(value).__name__}"
        ) from None
    if arr.ndim == 0:
        arr = arr.reshape(1)
    if arr.ndim != 1:
        if arr.ndim == 2 and 1 in arr.shape:
            arr = arr.ravel()
        else:
            raise ValueError(
                f"{name} must be a 1-D vector; found an array of shape {arr.shape}"
            )
    if size is not None and arr.shape[0] != size:
        raise ValueError(f"{name} must have length {size}; found length {arr.shape[0]}")
    if not np.all(np.isfinite(arr)):
        idx = int(np.flatnonzero(~np.isfinite(arr))[0])
        raise ValueError(f"{name} must be finite; found {arr[idx]} at index {idx}")
    return arr


def positive_scalar(name, value, *, allow_zero=False, allow_none=False):
    """Return ``value`` as a positive finite float (or ``None`` if allowed)."""
    if value is None:
        if allow_none:
            return None
        raise TypeError(f"{name} is required; found None")
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a real number; found {type(value).__name__}")
    value = float(value)
    if not math.isfinite(value) or value < 0 or (value == 0 and not allow_zero):
        want = "non-negative" if allow_zero else "positive"
        raise ValueError(f"{name} must be a finite {want} number; found {value}")
    return value


def as_int(name, value, minimum=1, allow_none=False):
    """``value`` as an int >= ``minimum`` (or None if allowed), else an error naming it.
    numpy integers count; bools do not."""
    if value is None and allow_none:
        return None
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) \
            or value < minimum:
        raise ValueError(f"{name} must be an int >= {minimum}"
                         f"{' or None' if allow_none else ''}; found {value!r}")
    return int(value)


def check_covariance(name, M, *, definite=True):
    """Return the symmetric part of the square matrix ``M`` after checking that it is
    symmetric and positive definite (``definite``) or semidefinite."""
    scale = max(1.0, float(np.abs(M).max())) if M.size else 1.0
    if not np.allclose(M, M.T, rtol=1e-10, atol=1e-14 * scale):
        raise ValueError(f"{name} must be symmetric; found max |{name} - {name}^T| = "
                         f"{np.abs(M - M.T).max():.3g}")
    M = (M + M.T) / 2
    lam = np.linalg.eigvalsh(M)
    if definite and (lam[0] <= 1e-12 * max(lam[-1], 0.0) or lam[-1] <= 0):
        raise ValueError(f"{name} must be positive definite; found smallest eigenvalue "
                         f"{lam[0]:.3g}")
    if not definite and lam[0] < -1e-12 * max(abs(lam[-1]), abs(lam[0])):
        raise ValueError(f"{name} must be positive semidefinite; found smallest "
                         f"eigenvalue {lam[0]:.3g}")
    return M


def check_kwargs(func_name, kwargs):
    """Raise ``TypeError`` for unexpected keyword arguments, like Python does."""
    if kwargs:
        names = ", ".join(sorted(kwargs))
        raise TypeError(f"{func_name}() got unexpected keyword argument(s): {names}")


def check_choice(name, value, allowed):
    """Raise ``ValueError`` unless ``value`` is one of ``allowed``."""
    if value not in allowed:
        raise ValueError(
            f"{name} must be one of {', '.join(map(repr, allowed))}; found {value!r}"
        )
    return value


def check_name(name, arg="name", allow_none=True):
    """Raise ``TypeError`` unless ``name`` is a str (or None where allowed): a system's
    name, which python-control would otherwise refuse with a regular-expression error."""
    if name is None and allow_none:
        return name
    if not isinstance(name, str):
        raise TypeError(f"{arg} must be a str{' or None' if allow_none else ''}; found "
                        f"{type(name).__name__}")
    return name

# ------------------------------------------------------------- times, trajectories, seeds
#: tolerance (s) used when a time is compared with a breakpoint or a window bound
TIME_TOL = 1e-9


# --------------------------------------------------------------------------- helpers
def as_generator(seed):
    """Return a ``numpy.random.Generator`` for ``seed``.

    Parameters
    ----------
    seed : int, numpy.random.Generator, numpy.random.SeedSequence or None
        An ``int`` (>= 0) or a ``SeedSequence`` seeds a new PCG64 generator; a
        ``Generator`` is returned unchanged (its stream is shared with the caller);
        ``None`` gives a generator seeded from OS entropy (not reproducible).

    Returns
    -------
    numpy.random.Generator

    Raises
    ------
    TypeError
        If ``seed`` is of another type (``bool`` and ``float`` included).
    ValueError
        If ``seed`` is a negative integer.

    Examples
    --------
    >>> a = as_generator(7).random()
    >>> b = as_generator(7).random()
    >>> a == b
    True
    >>> rng = as_generator(1)
    >>> as_generator(rng) is rng
    True
    """
    if isinstance(seed, np.random.Generator):
        return seed
    if seed is None or isinstance(seed, np.random.SeedSequence):
        return np.random.default_rng(seed)
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral):
        raise TypeError(
            "seed must be an int >= 0, a numpy.random.Generator, a SeedSequence or None; "
            f"found {type(seed).__name__}"
        )
    if seed < 0:
        raise ValueError(f"seed must be a non-negative int; found {seed}")
    return np.random.default_rng(int(seed))


def real(name, value, *, positive=False, nonneg=False, allow_none=False):
    """Return ``value`` as a finite float, checking its sign ."""
    if type(value) is not float:  # the common case first (a PID is built per simulation)
        if value is None:
            if allow_none:
                return None
            raise TypeError(f"{name} must be a real number; found None")
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise TypeError(f"{name} must be a real number; found {type(value).__name__}")
        value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite; found {value}")
    if positive and value <= 0:
        raise ValueError(f"{name} must be positive; found {value}")
    if nonneg and value < 0:
        raise ValueError(f"{name} must be non-negative; found {value}")
    return value


def as_timepts(timepts, name="timepts"):
    """Return ``timepts`` as a finite, strictly increasing 1-D float array ."""
    try:
        t = np.asarray(timepts, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(
            f"{name} must be a 1-D array of times; found {type(timepts).__name__}"
        ) from None
    if t.ndim != 1 or t.size == 0:
        raise ValueError(
            f"{name} must be a non-empty 1-D array; found an array of shape {t.shape}"
        )
    if not np.all(np.isfinite(t)):
        idx = int(np.flatnonzero(~np.isfinite(t))[0])
        raise ValueError(f"{name} must be finite; found {t[idx]} at index {idx}")
    if t.size > 1 and np.any(np.diff(t) <= 0):
        idx = int(np.flatnonzero(np.diff(t) <= 0)[0])
        raise ValueError(
            f"{name} must be strictly increasing; found {name}[{idx}]={t[idx]} "
            f">= {name}[{idx + 1}]={t[idx + 1]}"
        )
    return t


def as_traj(name, value, n_time=None):
    """Return a finite float array of shape (T,) or (N, T) (time last)."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(
            f"{name} must be an array of numbers; found {type(value).__name__}"
        ) from None
    if arr.ndim not in (1, 2) or arr.shape[-1] == 0:
        raise ValueError(
            f"{name} must have shape (T,) or (N, T) with T > 0; found shape {arr.shape}"
        )
    if n_time is not None and arr.shape[-1] != n_time:
        raise ValueError(
            f"{name} must have {n_time} samples along its last (time) axis; "
            f"found shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        bad = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
        raise ValueError(f"{name} must be finite; found {arr[bad]} at index {bad}")
    return arr


def as_times(t, name="t"):
    """Return ``t`` as a finite float array (any shape) and whether it was scalar."""
    try:
        arr = np.asarray(t, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(
            f"{name} must be a real number or array; found {type(t).__name__}"
        ) from None
    if not np.all(np.isfinite(arr)):
        bad = arr[~np.isfinite(arr)].flat[0]
        raise ValueError(f"{name} must be finite; found {bad}")
    return arr, arr.ndim == 0


def check_substeps(substeps):
    """``substeps`` as None (the plant's default) or an int >= 1."""
    if substeps is not None and (isinstance(substeps, bool) or not isinstance(
            substeps, numbers.Integral) or substeps < 1):
        raise ValueError("substeps must be None (the plant's default) or an int >= 1; "
                         f"found {substeps!r}")
    return None if substeps is None else int(substeps)


def check_output_path(path, option, *, directory=False):
    """Check, before any work, that a command can write its output at ``path``.

    A directory (``directory=True``) is created if needed and must take a new file; a
    file's directory must exist, the file must not be a directory and must open for
    appending (a file that did not exist is removed again). Nothing is overwritten.

    Parameters
    ----------
    path : str or os.PathLike
    option : str
        The option that gave the path, for the message (``"--out"``).
    directory : bool
        ``path`` is a directory rather than a file.

    Raises
    ------
    OSError
        With a one-line message naming the option, the path and the reason.

    Examples
    --------
    >>> import os, tempfile
    >>> d = tempfile.mkdtemp()
    >>> check_output_path(os.path.join(d, "new", "dir"), "--out", directory=True)
    >>> check_output_path(os.path.join(d, "missing", "x.json"), "--json")
    Traceback (most recent call last):
    ...
    FileNotFoundError: --json ...x.json: the directory ...missing does not exist
    """
    import os
    import tempfile

    path = os.fspath(path)
    if directory:
        if os.path.exists(path) and not os.path.isdir(path):
            raise NotADirectoryError(f"{option} {path}: exists and is not a directory")
        try:
            os.makedirs(path, exist_ok=True)
            with tempfile.TemporaryFile(dir=path):
                pass
        except OSError as exc:
            raise type(exc)(f"{option} {path}: cannot write there "
                            f"({exc.strerror or exc})") from None
        return
    if os.path.isdir(path):
        raise IsADirectoryError(f"{option} {path}: is a directory, not a file")
    parent = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(parent):
        raise FileNotFoundError(f"{option} {path}: the directory {parent} does not exist")
    existed = os.path.exists(path)
    try:
        with open(path, "a"):
            pass
    except OSError as exc:
        raise type(exc)(f"{option} {path}: cannot write it ({exc.strerror or exc})") from None
    if not existed:
        os.remove(path)


def describe(value):
    """What a bad array argument was, for an error message: its shape when it holds
    numbers, else the value itself (shortened)."""
    try:
        if np.asarray(value).dtype.kind in "biuf":
            return f"shape {np.shape(value)}"
    except (TypeError, ValueError):  # ragged nested sequences
        pass
    return brief(value)


def brief(value):
    """``repr(value)``, shortened to 60 characters for an error message."""
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def array_key(a):
    """A cache key for an array argument: its shape and bytes (None stays None)."""
    if a is None:
        return None
    a = np.asarray(a, float)
    return a.shape, a.tobytes()


def nonlinearity_value(out, n, x, u):
    """A nonlinearity's value ``phi(x, u)`` checked: a finite float vector of length n,
    else an error naming the nonlinearity, the expected and the found."""
    try:
        val = np.asarray(out, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"nonlinearity(x, u) must return a real vector of length {n}; "
                        f"found {type(out).__name__}") from None
    if val.shape != (n,):
        if val.size != n:
            raise ValueError(f"nonlinearity(x, u) must return a vector of length {n}; "
                             f"found shape {val.shape}")
        val = val.reshape(n)
    if not np.all(np.isfinite(val)):
        raise ValueError(f"nonlinearity(x, u) returned non-finite values at x={x}, u={u}")
    return val


def as_intervals(intervals):
    """``intervals`` as a list of float pairs ``(t_on, t_off)`` with ``t_off > t_on``."""
    if isinstance(intervals, (str, bytes)) or not hasattr(intervals, "__iter__"):
        raise TypeError("intervals must be a list of (t_on, t_off) pairs; found "
                        f"{type(intervals).__name__}")
    out = []
    for item in intervals:
        try:
            t_on, t_off = (float(v) for v in item)
        except (TypeError, ValueError):
            raise TypeError(
                f"intervals must be a list of (t_on, t_off) pairs; found {item!r}"
            ) from None
        if math.isnan(t_on) or math.isnan(t_off) or not t_off > t_on:
            raise ValueError(f"each interval needs t_off > t_on; found ({t_on}, {t_off})")
        out.append((t_on, t_off))
    return out
