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
