"""Unknown input observers: the linear UIO (19) and the Lipschitz UIO (41).

.. math::

    z_{k+1} &= F z_k + \\Sigma\\bar B u_k + L y_k \\;[+\\; \\Sigma\\bar\\phi(\\hat x_k, u_k)] \\\\
    \\hat{\\bar x}_k &= z_k + H y_k, \\qquad \\hat y_k = \\bar C\\hat{\\bar x}_k, \\qquad
    r_k = y_k - \\hat y_k \\;\\text{(55)}

with :math:`\\Sigma = I - H\\bar C` (21), :math:`F = \\Sigma\\bar A - L_1\\bar C`,
:math:`L_2 = FH`, :math:`L = L_1 + L_2` (26)/(43). The estimate is
:math:`\\hat{\\bar x} = [\\hat x; \\hat s]` (Step 4 of the design procedure). A plant
feedthrough D (not in the paper) is handled by using :math:`y_k - Du_k` for y.

Objects are normally returned by :func:`sftc.design_uio` (certified) or
:func:`sftc.observer_from_gain` (certificate computed, possibly failing, with a warning).

The package: ``_uio`` (:class:`UnknownInputObserver`, (19)) and ``_lipschitz``
(:class:`LipschitzUIO`, (41)); both are used as ``sftc.observer.X`` or ``sftc.X``.
"""

from ._lipschitz import LipschitzUIO
from ._uio import Estimate, UnknownInputObserver

__all__ = ["UnknownInputObserver", "LipschitzUIO", "Estimate"]
