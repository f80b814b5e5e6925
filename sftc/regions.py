"""LMI pole regions for discrete-time observers.

Every region is an *LMI region* in the sense of Chilali and Gahinet: an open set

.. math::

    \\mathcal D = \\{z \\in \\mathbb C : f_{\\mathcal D}(z) = L + Mz + M^T\\bar z \\prec 0\\}

with L symmetric. Every eigenvalue of F lies in :math:`\\mathcal D` if (and, for one
region, only if) there is :math:`P \\succ 0` with

.. math::

    L \\otimes P + M \\otimes (PF) + M^T \\otimes (F^TP) \\prec 0 ,

which is linear in P and Q = P L1 since :math:`PF = P\\Sigma\\bar A - Q\\bar C` (test with a
right eigenvector ``F v = z v``: ``(I (x) v)^* [...] (I (x) v) = (v^* P v) f(z)``).

- :class:`Disk` D(alpha, r): ``L = [[-1, -alpha], [-alpha, -r^2]]``, ``M = [[0, 1],
  [0, 0]]``; the inequality is then exactly the paper's (32)/(46) (Lemma 2, stated in the
  paper for continuous time; in discrete time the same matrix inequality is equivalent by
  a Schur complement to ``||(F - alpha I)/r||_P < 1``). It keeps its own fast code path.
- :class:`HalfPlane` ``Re z < c`` (no slow real drift) or ``Re z > c``: ``L = -+2c``,
  ``M = +-1``.
- :class:`Ellipse` with center q on the real axis and semi-axes a (real), b (imaginary).
- ``region1 & region2`` (:class:`Intersection`): every member at once, one LMI each with
  the same P (a sufficient condition; Chilali and Gahinet's block-diagonal L, M).

An observer needs its poles inside the open unit disk, so a region that is not contained
in it (a half-plane, a large ellipse) is intersected with the unit disk by
``sftc.regions.check_region``. A region with no point inside the unit disk, or an empty
intersection, is refused when it is built. Every region is convex and symmetric about the
real axis, so it is empty inside the unit disk exactly when its real points in (-1, 1)
are (:meth:`Region.real_interval`).

Membership (:meth:`Region.contains`) is tested with :meth:`Region.distance`, the gauge of
the region about an interior real point ``anchor``: ``z`` is inside exactly when the
distance is below 1, and for a disk it is ``|z - alpha| / r``.
"""

from dataclasses import dataclass

import numpy as np

from ._validate import real

__all__ = ["Region", "Disk", "HalfPlane", "Ellipse", "Intersection"]


class Region:
    """Base class of the LMI regions (see the module docstring).

    Subclasses define ``L``, ``M`` (the characteristic function
    ``f(z) = L + M z + M^T conj(z)``), :meth:`real_interval` and
    :attr:`within_unit_disk`.

    Examples
    --------
    >>> import sftc
    >>> strip = sftc.HalfPlane(0.2, "right") & sftc.HalfPlane(0.8, "left")
    >>> isinstance(strip, sftc.Region), strip.contains([0.5, 0.5 + 0.9j, 0.9])
    (True, array([ True,  True, False]))
    """

    #: True when the whole region lies inside the open unit disk
    within_unit_disk = False

    @property
    def members(self):
        """The regions whose intersection this is (``(self,)`` for a single region).

        Examples
        --------
        >>> from sftc import Disk, HalfPlane
        >>> len((Disk(0.5, 0.4) & HalfPlane(0.6)).members), Disk(0.5, 0.4).members
        (2, (Disk(center=0.5, radius=0.4),))
        """
        return (self,)

    def characteristic(self, z):
        """``f(z) = L + M z + M^T conj(z)`` (Hermitian; negative definite inside).

        Examples
        --------
        >>> from sftc import HalfPlane
        >>> HalfPlane(0.5).characteristic(0.2)      # 2 Re z - 2c
        array([[-0.6+0.j]])
        """
        z = complex(z)
        return self.L + self.M * z + self.M.T * np.conj(z)

    def real_interval(self):
        """Open interval ``(lo, hi)`` of the real points of the region (may be infinite).

        Examples
        --------
        >>> from sftc import Disk, HalfPlane
        >>> Disk(0.5, 0.3).real_interval(), HalfPlane(0.5, "right").real_interval()
        ((0.2, 0.8), (0.5, inf))
        """
        raise NotImplementedError

    @property
    def anchor(self):
        """Interior real point about which :meth:`distance` is measured (the middle of
        the real points inside the unit disk).

        Examples
        --------
        >>> from sftc import HalfPlane
        >>> HalfPlane(0.5).anchor        # middle of (-1, 0.5)
        -0.25
        """
        lo, hi = self.real_interval()
        return (max(lo, -1.0) + min(hi, 1.0)) / 2

    def _gauge(self, z, z0):
        """Gauge of the region about the interior point z0 (< 1 inside): the smallest
        t > 0 with z0 + (z - z0)/t inside, i.e. ``lambda_max(B, A0)`` for
        ``A0 = -f(z0)``, ``B = M w + M^T conj(w)``, ``w = z - z0``."""
        A0 = -np.real(self.characteristic(z0))
        R = np.linalg.cholesky(A0)
        Ri = np.linalg.inv(R)
        z = np.asarray(z, dtype=complex)
        out = np.empty(z.shape)
        for idx, zi in np.ndenumerate(z):
            w = zi - z0
            B = self.M * w + self.M.T * np.conj(w)
            lam = np.linalg.eigvalsh(Ri @ B @ Ri.conj().T)
            out[idx] = max(0.0, float(lam[-1]))
        return out

    def distance(self, z):
        """Normalised distance (< 1 inside): the gauge about :attr:`anchor`.

        Examples
        --------
        >>> from sftc import HalfPlane
        >>> HalfPlane(0.5).distance([-0.25, 0.5, 1.25])
        array([0., 1., 2.])
        """
        return self._gauge(z, self.anchor)

    def contains(self, z, tol=0.0):
        """True where ``distance(z) < 1 - tol``.

        Examples
        --------
        >>> from sftc import Ellipse
        >>> Ellipse(0.5, 0.4, 0.1).contains([0.85, 0.5 + 0.2j])
        array([ True, False])
        """
        return self.distance(z) < 1.0 - tol

    def inner_disk(self):
        """A disk inside the region and the unit disk, centred at :attr:`anchor` (used
        only to choose coordinates for the solver, see :mod:`sftc.lmi.scaling`).

        Examples
        --------
        >>> from sftc import HalfPlane
        >>> HalfPlane(0.5).inner_disk()
        Disk(center=-0.25, radius=0.75)
        """
        z0 = self.anchor
        r = min([1.0 - abs(z0)] + [m._inner_radius(z0) for m in self.members])
        return Disk(z0, r)

    def lmis(self, P, PF, ops):
        """The region's LMI matrices ``L (x) P + M (x) PF + M^T (x) PF^T``, one per
        member (each must be negative definite, with the same P).

        Examples
        --------
        >>> import operator, numpy as np
        >>> from sftc import HalfPlane
        >>> from sftc.lmi.theorems import Ops
        >>> ops = Ops(np.block, operator.matmul)
        >>> [M.round(12).tolist() for M in HalfPlane(0.5).lmis(np.eye(1), np.eye(1) / 5, ops)]
        [[[-0.6]]]
        """
        out = []
        for m in self.members:
            L, M = m.L, m.M
            k = L.shape[0]
            rows = []
            for i in range(k):
                row = []
                for j in range(k):
                    # Python floats: a numpy scalar times a modelling expression
                    # (picos) would try to broadcast it as an array
                    blk = float(L[i, j]) * P
                    if M[i, j]:
                        blk = blk + float(M[i, j]) * PF
                    if M[j, i]:
                        blk = blk + float(M[j, i]) * PF.T
                    row.append(blk)
                rows.append(row)
            B = ops.bmat(rows)
            out.append((B + B.T) / 2)
        return out

    def __and__(self, other):
        if not isinstance(other, Region):
            return NotImplemented
        return Intersection(*self.members, *other.members)


@dataclass(frozen=True)
class Disk(Region):
    """Open disk D(center, radius) of the complex plane, center on the real axis.

    Parameters
    ----------
    center : float
        Real center alpha (the paper's alpha).
    radius : float
        Radius r > 0. ``|center| + radius`` must be at most 1 (inside the unit disk).

    See Also
    --------
    design_uio : The region argument.

    Examples
    --------
    >>> from sftc import Disk
    >>> d = Disk(0.5, 0.3)
    >>> d.contains([0.6, 0.9j])
    array([ True, False])
    >>> Disk(0.9, 0.2)
    Traceback (most recent call last):
    ...
    ValueError: region must lie inside the open unit disk (|center| + radius <= 1); found Disk(center=0.9, radius=0.2) with |center| + radius = 1.1
    """

    center: float = 0.0
    radius: float = 1.0
    within_unit_disk = True

    def __post_init__(self):
        for name in ("center", "radius"):
            object.__setattr__(self, name, real(f"Disk {name}", getattr(self, name)))
        if self.radius <= 0:
            raise ValueError(f"Disk radius must be positive; found {self.radius}")
        reach = abs(self.center) + self.radius
        if reach > 1.0 + 1e-12:
            raise ValueError(
                "region must lie inside the open unit disk (|center| + radius <= 1); "
                f"found {self!r} with |center| + radius = {reach:.6g}"
            )

    @property
    def L(self):
        """``[[-1, -alpha], [-alpha, -r^2]]`` (the form of (32)).

        Examples
        --------
        >>> Disk(0.5, 0.3).L.tolist()
        [[-1.0, -0.5], [-0.5, -0.09]]
        """
        return np.array([[-1.0, -self.center], [-self.center, -self.radius ** 2]])

    @property
    def M(self):
        """``[[0, 1], [0, 0]]``.

        Examples
        --------
        >>> Disk(0.5, 0.3).M.tolist()
        [[0.0, 1.0], [0.0, 0.0]]
        """
        return np.array([[0.0, 1.0], [0.0, 0.0]])

    @property
    def anchor(self):
        """The center (the gauge about it is ``|z - center| / radius``).

        Examples
        --------
        >>> Disk(0.5, 0.3).anchor
        0.5
        """
        return self.center

    def real_interval(self):
        """``(center - radius, center + radius)``.

        Examples
        --------
        >>> Disk(0.5, 0.25).real_interval()
        (0.25, 0.75)
        """
        return (self.center - self.radius, self.center + self.radius)

    def _inner_radius(self, z0):
        return self.radius - abs(z0 - self.center)

    def inner_disk(self):
        """The disk itself.

        Examples
        --------
        >>> Disk(0.5, 0.3).inner_disk()
        Disk(center=0.5, radius=0.3)
        """
        return self

    def distance(self, z):
        """Normalised distance ``|z - center| / radius`` (< 1 inside).

        Examples
        --------
        >>> Disk(0.5, 0.3).distance([0.5, 0.8, 0.5 + 0.15j])
        array([0. , 1. , 0.5])
        """
        return np.abs(np.asarray(z) - self.center) / self.radius

    def contains(self, z, tol=0.0):
        """True where ``|z - center| < radius * (1 - tol)``.

        Examples
        --------
        >>> Disk(0.5, 0.3).contains([0.5, 0.79, 0.8])
        array([ True,  True, False])
        >>> Disk(0.5, 0.3).contains([0.79], tol=0.1)
        array([False])
        """
        return self.distance(z) < 1.0 - tol

    def shrink(self, factor):
        """Concentric disk with the radius multiplied by ``factor``.

        Examples
        --------
        >>> Disk(0.5, 0.3).shrink(0.5)
        Disk(center=0.5, radius=0.15)
        """
        return Disk(self.center, self.radius * factor)


def _check_meets_unit_disk(region):
    lo, hi = region.real_interval()
    if not max(lo, -1.0) < min(hi, 1.0):
        raise ValueError(
            f"region must have points inside the open unit disk (the observer's poles "
            f"must be stable); found {region!r}, whose real points ({lo:.6g}, {hi:.6g}) "
            "miss (-1, 1)")


@dataclass(frozen=True)
class HalfPlane(Region):
    """Half-plane ``Re z < bound`` (side "left") or ``Re z > bound`` (side "right").

    Parameters
    ----------
    bound : float
        The real abscissa c of the boundary.
    side : {"left", "right"}
        "left" (default): ``Re z < c``, for example no slow real drift (no pole near 1);
        "right": ``Re z > c``, for example no sign-alternating pole.

    Notes
    -----
    Characteristic function ``f(z) = +-(z + conj(z) - 2c)``. A half-plane is not inside
    the unit disk: a design intersects it with the unit disk (``sftc.regions.check_region``).

    Examples
    --------
    >>> from sftc import HalfPlane
    >>> HalfPlane(0.9).contains([0.5, 0.95, -0.5 + 0.5j])
    array([ True, False,  True])
    >>> HalfPlane(1.0, "right")
    Traceback (most recent call last):
    ...
    ValueError: region must have points inside the open unit disk (the observer's poles must be stable); found HalfPlane(bound=1.0, side='right'), whose real points (1, inf) miss (-1, 1)
    """

    bound: float = 0.0
    side: str = "left"

    def __post_init__(self):
        object.__setattr__(self, "bound", real("HalfPlane bound", self.bound))
        if self.side not in ("left", "right"):
            raise ValueError("HalfPlane side must be 'left' (Re z < bound) or 'right' "
                             f"(Re z > bound); found {self.side!r}")
        _check_meets_unit_disk(self)

    @property
    def _sign(self):
        return 1.0 if self.side == "left" else -1.0

    @property
    def L(self):
        """``[[-2c]]`` (left) or ``[[2c]]`` (right).

        Examples
        --------
        >>> HalfPlane(0.5).L.tolist(), HalfPlane(0.5, "right").L.tolist()
        ([[-1.0]], [[1.0]])
        """
        return np.array([[-2.0 * self._sign * self.bound]])

    @property
    def M(self):
        """``[[1]]`` (left) or ``[[-1]]`` (right).

        Examples
        --------
        >>> HalfPlane(0.5).M.tolist()
        [[1.0]]
        """
        return np.array([[self._sign]])

    def real_interval(self):
        """``(-inf, c)`` or ``(c, inf)``.

        Examples
        --------
        >>> HalfPlane(0.5).real_interval()
        (-inf, 0.5)
        """
        return (-np.inf, self.bound) if self.side == "left" else (self.bound, np.inf)

    def _inner_radius(self, z0):
        return abs(self.bound - z0)


@dataclass(frozen=True)
class Ellipse(Region):
    """Open ellipse with center on the real axis, axes along the real and imaginary axes.

    Parameters
    ----------
    center : float
        Real center q.
    a : float
        Semi-axis along the real axis, > 0.
    b : float
        Semi-axis along the imaginary axis, > 0 (``b < a`` limits the damped
        oscillation of the poles more than their decay).

    Notes
    -----
    ``f(z) = [[-1, alpha w + beta conj(w)], [*, -1]]`` with ``w = z - q``,
    ``alpha = (1/a + 1/b)/2``, ``beta = (1/a - 1/b)/2``: negative definite exactly when
    ``(Re w / a)^2 + (Im w / b)^2 < 1``.

    Examples
    --------
    >>> from sftc import Ellipse
    >>> e = Ellipse(0.5, 0.4, 0.1)
    >>> e.contains([0.85, 0.5 + 0.05j, 0.5 + 0.2j]), e.within_unit_disk
    (array([ True,  True, False]), True)
    >>> Ellipse(0.5, -0.4, 0.1)
    Traceback (most recent call last):
    ...
    ValueError: Ellipse a must be positive; found -0.4
    """

    center: float = 0.0
    a: float = 1.0
    b: float = 1.0

    def __post_init__(self):
        for name in ("center", "a", "b"):
            object.__setattr__(self, name, real(f"Ellipse {name}", getattr(self, name)))
            if name != "center" and getattr(self, name) <= 0:
                raise ValueError(f"Ellipse {name} must be positive; found {getattr(self, name)}")
        _check_meets_unit_disk(self)

    @property
    def within_unit_disk(self):
        """True when the closed ellipse lies inside the closed unit disk.

        Examples
        --------
        >>> Ellipse(0.0, 0.5, 0.5).within_unit_disk, Ellipse(0.5, 0.6, 0.1).within_unit_disk
        (True, False)
        """
        # |z|^2 on the boundary: (q + a c)^2 + b^2 (1 - c^2), c = cos(theta) in [-1, 1]
        q, a, b = self.center, self.a, self.b
        cands = [-1.0, 1.0]
        if b > a:
            cands.append(float(np.clip(q * a / (b * b - a * a), -1.0, 1.0)))
        return max((q + a * c) ** 2 + b * b * (1 - c * c) for c in cands) <= 1.0 + 1e-12

    @property
    def L(self):
        """``[[-1, -q/a], [-q/a, -1]]``.

        Examples
        --------
        >>> Ellipse(0.5, 0.5, 0.25).L.tolist()
        [[-1.0, -1.0], [-1.0, -1.0]]
        """
        s = -self.center / self.a
        return np.array([[-1.0, s], [s, -1.0]])

    @property
    def M(self):
        """``[[0, alpha], [beta, 0]]``, ``alpha, beta = (1/a +- 1/b) / 2``.

        Examples
        --------
        >>> Ellipse(0.5, 0.5, 0.25).M.tolist()
        [[0.0, 3.0], [-1.0, 0.0]]
        """
        al = (1 / self.a + 1 / self.b) / 2
        be = (1 / self.a - 1 / self.b) / 2
        return np.array([[0.0, al], [be, 0.0]])

    def real_interval(self):
        """``(center - a, center + a)``.

        Examples
        --------
        >>> Ellipse(0.5, 0.25, 0.1).real_interval()
        (0.25, 0.75)
        """
        return (self.center - self.a, self.center + self.a)

    def _inner_radius(self, z0):
        th = np.linspace(0.0, np.pi, 2049)
        d = np.hypot(self.center + self.a * np.cos(th) - z0, self.b * np.sin(th))
        return 0.99 * float(d.min())  # grid minimum, kept safely inside


class Intersection(Region):
    """Intersection of regions: every pole must lie in every member.

    Usually built with ``&``: ``Disk(0.5, 0.45) & HalfPlane(0.9)``.

    Parameters
    ----------
    *members : Region
        At least one region; nested intersections are flattened and repeated members
        dropped.

    Raises
    ------
    ValueError
        The members have no common point inside the unit disk.

    Examples
    --------
    >>> from sftc import Disk, HalfPlane
    >>> r = Disk(0.5, 0.45) & HalfPlane(0.9)
    >>> r
    Disk(center=0.5, radius=0.45) & HalfPlane(bound=0.9, side='left')
    >>> r.contains([0.6, 0.92]), r.real_interval()
    (array([ True, False]), (0.04999999999999999, 0.9))
    >>> Disk(0.5, 0.3) & HalfPlane(0.1)
    Traceback (most recent call last):
    ...
    ValueError: region Disk(center=0.5, radius=0.3) & HalfPlane(bound=0.1, side='left') is empty: its members have no common point inside the unit disk (their real points (0.2, 0.8), (-inf, 0.1) do not overlap in (-1, 1))
    """

    def __init__(self, *members):
        flat = []
        for m in members:
            if not isinstance(m, Region):
                raise TypeError("Intersection members must be sftc regions (Disk, HalfPlane, "
                                f"Ellipse); found {type(m).__name__}")
            for mm in m.members:
                if mm not in flat:
                    flat.append(mm)
        if not flat:
            raise ValueError("Intersection needs at least one region; found none")
        self._members = tuple(flat)
        lo, hi = self.real_interval()
        if not max(lo, -1.0) < min(hi, 1.0):
            ivs = ", ".join(f"({a:.6g}, {b:.6g})" for a, b in
                            (m.real_interval() for m in flat))
            raise ValueError(
                f"region {self!r} is empty: its members have no common point inside the "
                f"unit disk (their real points {ivs} do not overlap in (-1, 1))")

    @property
    def members(self):
        """The member regions (flattened).

        Examples
        --------
        >>> from sftc import Disk, HalfPlane
        >>> (Disk(0.5, 0.45) & HalfPlane(0.9) & HalfPlane(0.2, "right")).members[2]
        HalfPlane(bound=0.2, side='right')
        """
        return self._members

    @property
    def within_unit_disk(self):
        """True when some member lies inside the unit disk.

        Examples
        --------
        >>> from sftc import Disk, HalfPlane
        >>> (HalfPlane(0.9) & HalfPlane(0.2, "right")).within_unit_disk
        False
        """
        return any(m.within_unit_disk for m in self._members)

    def real_interval(self):
        """Common part of the members' real intervals.

        Examples
        --------
        >>> from sftc import HalfPlane
        >>> (HalfPlane(0.9) & HalfPlane(0.2, "right")).real_interval()
        (0.2, 0.9)
        """
        ivs = [m.real_interval() for m in self._members]
        return (max(a for a, _ in ivs), min(b for _, b in ivs))

    def distance(self, z):
        """Largest member gauge about the common :attr:`anchor` (< 1 inside all).

        Examples
        --------
        >>> from sftc import HalfPlane
        >>> (HalfPlane(0.9) & HalfPlane(0.1, "right")).distance([0.5, 0.9, 0.3])
        array([0. , 1. , 0.5])
        """
        z0 = self.anchor
        return np.max([m._gauge(z, z0) for m in self._members], axis=0)

    def __eq__(self, other):
        return isinstance(other, Intersection) and set(self._members) == set(other._members)

    def __hash__(self):
        return hash(frozenset(self._members))

    def __repr__(self):
        return " & ".join(repr(m) for m in self._members)


UNIT_DISK = Disk(0.0, 1.0)


def check_region(region):
    """Validate ``region`` (default: the open unit disk) and return the region a design
    uses: the region itself when it lies inside the unit disk, else its intersection with
    the unit disk (the observer's poles must be stable).

    Examples
    --------
    >>> from sftc import Disk, HalfPlane
    >>> check_region(None), check_region(Disk(0.5, 0.3))
    (Disk(center=0.0, radius=1.0), Disk(center=0.5, radius=0.3))
    >>> check_region(HalfPlane(0.9))
    HalfPlane(bound=0.9, side='left') & Disk(center=0.0, radius=1.0)
    >>> check_region((0.5, 0.3))
    Traceback (most recent call last):
    ...
    TypeError: region must be an sftc.Disk, sftc.HalfPlane, sftc.Ellipse or an intersection of them (region1 & region2); found tuple
    """
    if region is None:
        return UNIT_DISK
    if not isinstance(region, Region):
        raise TypeError(
            "region must be an sftc.Disk, sftc.HalfPlane, sftc.Ellipse or an intersection "
            f"of them (region1 & region2); found {type(region).__name__}"
        )
    if not region.within_unit_disk:
        region = region & UNIT_DISK
    return region
