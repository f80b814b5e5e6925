"""The paper's sensor fault (58): its profile, intervals and gap policies.

Evaluated here; documented and re-exported by :mod:`sftc.casestudy.scenario`, which
builds on :mod:`sftc.faults` (one import direction: the case study imports the library).
"""

import numpy as np

from .._validate import TIME_TOL, as_times, as_timepts
from ._signal import FaultSignal

__all__ = ["GAP_POLICIES", "PAPER_FAULT_BREAKPOINTS", "check_gap", "paper_fault",
           "paper_fault_intervals", "paper_profile"]

# policies for the gap [7.75, 8.75) s where (58) is undefined
GAP_POLICIES = ("zero", "hold", "interp")

# breakpoints of (58) in seconds; the piece starting at each applies from it on
PAPER_FAULT_BREAKPOINTS = (2.945, 3.9275, 7.0, 7.25, 7.75, 8.75, 10.0)

_GAP_START_VALUE = -2.55 * 7.75 + 17.7  # -2.0625, the 5th piece of (58) at 7.75 s
_GAP_END_VALUE = 0.8125 * 8.75 - 6.034375  # 1.075, the 6th piece of (58) at 8.75 s


def check_gap(gap):
    """``gap`` checked against :data:`GAP_POLICIES`."""
    if gap not in GAP_POLICIES:
        raise ValueError(
            f"gap must be one of {', '.join(map(repr, GAP_POLICIES))}; found {gap!r}"
        )
    return gap



def paper_fault(t, gap="zero"):
    r"""Return the paper's sensor fault profile (58).

    Parameters
    ----------
    t : float or array_like
        Time(s) in seconds.
    gap : {"zero", "hold", "interp"}
        Value on [7.75, 8.75) s, where (58) is undefined: ``"zero"`` (default) 0,
        ``"hold"`` -2.0625 (the previous piece's value at 7.75 s), ``"interp"`` the line
        from -2.0625 at 7.75 s to 1.075 at 8.75 s.

    Returns
    -------
    float or numpy.ndarray
        ``s(t)``, same shape as ``t``.

    Raises
    ------
    ValueError
        If ``gap`` is not a known policy, or ``t`` is not finite.

    Notes
    -----
    With left-closed pieces (the new piece starts at its breakpoint):

    .. math::

        s(t) = \begin{cases}
        0 & t < 2.945 \\
        0.75 \sin(8 t) + 1 & 2.945 \le t < 3.9275 \\
        0.75 & 3.9275 \le t < 7 \\
        2.55 t - 17.1 & 7 \le t < 7.25 \\
        -2.55 t + 17.7 & 7.25 \le t < 7.75 \\
        \text{gap policy} & 7.75 \le t < 8.75 \\
        0.8125 t - 6.034375 & 8.75 \le t < 10 \\
        0 & t \ge 10
        \end{cases}

    The paper's (58) has closed intervals on both sides and no piece on (7.75, 8.75);
    this departs from it only where it is ambiguous or silent. See :mod:`sftc.casestudy.scenario`
    for the list of jumps.

    References
    ----------
    The paper, eq (58).

    Examples
    --------
    >>> [round(paper_fault(t), 4) for t in (2.0, 5.0, 7.25, 8.0, 9.0, 10.0)]
    [0.0, 0.75, -0.7875, 0.0, 1.2781, 0.0]
    >>> round(paper_fault(8.0, gap="hold"), 4), round(paper_fault(8.0, gap="interp"), 4)
    (-2.0625, -1.2781)
    """
    check_gap(gap)
    arr, scalar = as_times(t)
    # piece index: number of breakpoints at or before t (left-closed pieces)
    piece = np.searchsorted(np.asarray(PAPER_FAULT_BREAKPOINTS) - TIME_TOL, arr, side="right")
    if gap == "zero":
        gap_value = np.zeros_like(arr)
    elif gap == "hold":
        gap_value = np.full_like(arr, _GAP_START_VALUE)
    else:  # "interp"
        gap_value = _GAP_START_VALUE + (arr - 7.75) * (_GAP_END_VALUE - _GAP_START_VALUE)
    out = np.select(
        [piece == k for k in range(8)],
        [
            np.zeros_like(arr),  # t < 2.945
            0.75 * np.sin(8.0 * arr) + 1.0,  # [2.945, 3.9275)
            np.full_like(arr, 0.75),  # [3.9275, 7)
            2.55 * arr - 17.1,  # [7, 7.25)
            -2.55 * arr + 17.7,  # [7.25, 7.75)
            gap_value,  # [7.75, 8.75): undefined in (58)
            0.8125 * arr - 6.034375,  # [8.75, 10)
            np.zeros_like(arr),  # t >= 10
        ],
    )
    return float(out) if scalar else out


def paper_fault_intervals(gap="zero"):
    """Return the ground-truth active intervals of (58).

    Parameters
    ----------
    gap : {"zero", "hold", "interp"}
        Gap policy, as in :func:`paper_fault`.

    Returns
    -------
    list of (float, float)
        Half-open intervals ``[t_on, t_off)`` in seconds.

    Examples
    --------
    >>> paper_fault_intervals()
    [(2.945, 7.75), (8.75, 10.0)]
    >>> paper_fault_intervals("interp")
    [(2.945, 10.0)]
    """
    check_gap(gap)
    if gap == "zero":
        return [(2.945, 7.75), (8.75, 10.0)]
    return [(2.945, 10.0)]


# --------------------------------------------------------------------------- generators
def paper_profile(timepts, gap="zero"):
    """Return the paper's sensor fault (58) as a :class:`FaultSignal`.

    Parameters
    ----------
    timepts : array_like, shape (T,)
        Sample times (s).
    gap : {"zero", "hold", "interp"}
        Policy on [7.75, 8.75) s where (58) is undefined; see
        :func:`sftc.casestudy.scenario.paper_fault`.

    Returns
    -------
    FaultSignal
        Additive; ``intervals`` are ``[(2.945, 7.75), (8.75, 10.0)]`` for ``gap="zero"``
        and ``[(2.945, 10.0)]`` for ``"hold"`` and ``"interp"``.

    Examples
    --------
    >>> import numpy as np
    >>> f = paper_profile(np.array([2.0, 5.0, 8.0, 9.0, 11.0]))
    >>> f.values.round(4).tolist()
    [0.0, 0.75, 0.0, 1.2781, 0.0]
    >>> f.intervals
    [(2.945, 7.75), (8.75, 10.0)]
    """
    t = as_timepts(timepts)
    values = paper_fault(t, gap=gap)
    return FaultSignal(
        values=values,
        intervals=paper_fault_intervals(gap),
        kind="paper",
        params={"gap": gap},
    )

