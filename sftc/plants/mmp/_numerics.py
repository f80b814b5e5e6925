"""Numerical constants shared by the numpy reference and the compiled stepper.

A leaf module (numpy only): :mod:`._physics` and :mod:`._stepping` compute with these
constants and :mod:`._kernels` copies them into the parameter array of the compiled
kernels, so that the kernels need nothing else of the package (no import circle).
"""

import math

import numpy as np

_SQRT_2E = math.sqrt(2.0 * math.e)

# typical magnitudes of the states, for difference steps and internal scaling
_STATE_SCALE = np.array([1e-2, 1e-1, 1e6, 1e6])
_FD_FLOOR = np.array([1e-4, 1e-4, 1e3, 1e3])

# SDIRK2 and its simplified Newton iteration, see :func:`mmp_step`
_SDIRK_GAMMA = 1.0 - 1.0 / math.sqrt(2.0)
_SQRT_EPS = math.sqrt(np.finfo(float).eps)
# relative step of the central differences of the stepper's tangent: their rounding
# error is eps / step = 2e-10, truncation about step^2. eps^(1/3) = 6e-6 would balance
# the two for a smooth f, but f has kinks (the valves' opening areas, the pilots), and a
# central difference that straddles one averages two slopes: the smaller step straddles
# six times less often (tests/test_mmp_fast.py)
_TANGENT_STEP = 1e-6
_SCALE_RATIO = _STATE_SCALE[None, None, :] / _STATE_SCALE[None, :, None]
_NEWTON_TOL = 1e-8  # on the Newton update, in units of _STATE_SCALE
_NEWTON_MAXITER = 8
#: Default number of times a sub-step may be halved when Newton does not converge.
DEFAULT_MAX_HALVINGS = 10
_MAX_HALVINGS_LIMIT = 30


def newton_failure(size, max_halvings, where=""):
    """The FloatingPointError of a Newton iteration that failed at the smallest step."""
    return FloatingPointError(
        f"the implicit MMP integration did not converge (scaled Newton update {size:.3g} "
        f"after {_NEWTON_MAXITER} iterations, sub-step halved {max_halvings} times{where}); "
        "increase substeps or max_halvings"
    )
