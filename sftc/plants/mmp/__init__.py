r"""The KYB mini motion package (MMP): parameters, physical and paper models.

The case-study plant of the paper (an electro-hydraulic actuator: a bidirectional
pump driving a single-rod cylinder against a spring, with two pilot-operated check
valves and two relief valves, Figure 1), in two forms:

- the **physical model** of eqs (1)-(11): four states ``x_p`` [m], ``v_p`` [m/s],
  ``P_h`` [Pa], ``P_r`` [Pa]; inputs pump speed ``omega`` [rad/s] and disturbance
  force ``d`` [N]. As a :class:`control.NonlinearIOSystem`
  (:func:`mmp_physical_model`), as a plain vectorised right-hand side
  (:func:`mmp_rhs`), as a fast fixed-step discrete form at ``Ts = 1 ms``
  (:func:`mmp_step`, :class:`MMPDiscrete`; compiled with numba when it is installed,
  ``sftc.plants.mmp._kernels``), and linearised and discretised
  (:func:`mmp_equilibrium`, :func:`mmp_jacobian`, :func:`linearize_mmp`);
- the **paper model**: the printed discrete matrices of (16) and section 4.3.1
  (:func:`mmp_paper_model`, the ``PAPER_*`` constants) and the matrix that formula
  (16) gives from the parameters (:func:`mmp_paper_formula_model`).

Conventions of the physical model
---------------------------------
Pressures are **gauge** pressures [Pa] (relative to atmosphere ``P_atm``). This is what
the paper's formulas imply: (1) balances ``A_h P_h - A_r P_r`` against the spring with
the rod end in atmosphere, and (10) drives the check valve by ``p_1 = -P_h``, i.e. the
reservoir is the zero of the pressure scale. The reservoir (accumulator) pressure is
the parameter ``P_res`` (default 0, atmospheric); absolute pressure is ``P + P_atm``.

- ``x_p > 0`` extends the piston (head chamber grows); the spring force ``K_sp x_p``
  opposes it; ``d > 0`` is a load force opposing extension (it is on the left of (1)).
- ``omega > 0`` pumps ``Q_pump = D_p omega`` (9) out of the rod-side line into the
  head-side line, (7)-(8), so positive pump speed extends the piston.
- Check valve v1 connects the reservoir to the head line, v2 the reservoir to the rod
  line. ``Q_1v``, ``Q_2v`` are flows *into* the chamber lines, driven by
  ``p_1 = P_res - P_h`` and ``p_2 = P_res - P_r``. Each opens when its control pressure
  ``p_1e = (P_res - P_h) + k_pv max(P_r - P_res, 0)`` (``p_2e`` alike, pilot from the other
  chamber) exceeds ``p_crack``: either the chamber is sucked below the reservoir (plain
  check valve) or the opposite chamber is pressurised (pilot). With ``P_res = 0`` and a
  pilot above the reservoir this is the paper's ``p_1e = k_pv P_r - P_h``, (10);
  departure: the pilot term is clamped at zero (a pilot piston only pushes), otherwise a
  sub-reservoir pilot holds a sucking valve shut and both chambers fall below vacuum.
- Relief valve v3 discharges the head line, v4 the rod line, to the reservoir.
  ``Q_3v``, ``Q_4v`` are flows *out of* the lines, driven by ``p_3 = P_h - P_res`` and
  ``p_4 = P_r - P_res``; each opens when its pressure exceeds ``p_set``, (11).
- The pump is an ideal flow source (no pump leakage, as in (9)); ``omega`` saturates at
  ``+-omega_max``.

Departures from the paper (each also noted where it is implemented)
--------------------------------------------------------------------
- (11) prints ``sqrt(2/rho * p_3 / (p_3^2 + p_3cr^2)^(1/4))``, the square root of a
  negative number when ``p_3 < 0``; (10)'s form ``sqrt(2/rho) p/(p^2 + p_cr^2)^(1/4)``
  (smooth, odd, turbulent for ``|p| >> p_cr``, laminar near 0) is used for all valves.
- ``p_3cr = (P_3/2 + P_atm)(1 - B_lam)`` is read as Simscape's
  ``(p_avg + P_atm)(1 - B_lam)`` with ``p_avg`` the mean gauge pressure of the two ports.
- (11) names both ``p_max`` and ``p_reg``; the relief valve is fully open at
  ``p_set + p_reg`` (:attr:`MMPParameters.p_relief_full`).
- Chamber volumes ``V_ch + A_h x_p`` and ``V_cr - A_r x_p`` are floored smoothly at
  ``V_min`` so that ``Delta_1``, ``Delta_2`` of (4)-(5) stay finite. With Table 1 the
  volumes are positive for ``-160.8 mm < x_p < 42.6 mm`` only
  (:attr:`MMPParameters.stroke_limits`), not for the 250 mm stroke of the cylinder.
- **End stops** (not in the paper) at ``x_min = -155 mm`` and ``x_max = 37 mm``, where
  the chambers keep 7.5 and 5.3 cm^3 of dead volume. Their force is added to (1):

  .. math::

      F_{stop} = K_{stop}\,\bigl(r(x_{min} - x_p) - r(x_p - x_{max})\bigr)
                 - B_{stop}\,v_p\,\bigl(r'(x_p - x_{max}) + r'(x_{min} - x_p)\bigr),

  ``r(e) = e^2/(2 delta_stop)`` for ``0 <= e <= delta_stop``, ``e - delta_stop/2``
  beyond, 0 for ``e <= 0``: a spring-damper contact whose stiffness and damping build
  up over the first ``delta_stop`` = 20 um of penetration (continuously
  differentiable in ``x_p``, for Newton), exactly zero between the stops. With
  ``K_stop = 1e8 N/m`` the piston penetrates 0.09 mm under the head side's relief
  force; with the pump running into a stop, the pressure builds up until the relief
  valve passes the pump's flow. Sources: :data:`PARAMETER_SOURCES`.
- **Cavitation floor** (not in the paper). The absolute pressure acting on the piston
  and the valves is bounded below by the oil's vapour pressure ``P_vap`` (1 kPa
  absolute). The states ``P_h``, ``P_r`` stay the chambers' pressure states of (4)-(5);
  what acts is (:func:`mmp_chamber_pressures`)

  .. math::

      P_{act} = P_{vap} - P_{atm} + m(P + P_{atm} - P_{vap}),\qquad
      m(z) = \begin{cases} z & z \ge w \\ (z + w)^2/(4w) & |z| < w \\
      0 & z \le -w \end{cases}

  with ``w = p_cav`` = 10 kPa: continuously differentiable, exactly the state above
  ``P_vap + p_cav`` (11 kPa absolute; normal operation stays above 40 kPa), so that the
  model is (1)-(11) unchanged there. Seen from the acting pressure this is an effective
  bulk modulus that drops smoothly to zero at the vapour pressure,
  ``dP_act/dt = beta_eff (...)/V`` with ``beta_eff = beta_e min(1, sqrt((P_act -
  P_vap + P_atm)/w))``; the state below the floor keeps what the acting pressure cannot,
  the vapour volume to refill before the pressure rises again, to first order ``V_vap
  = V (P_vap - P_atm - P)/beta_e``. (Written in the acting pressure, the same model
  would stop at ``P_vap`` forever: the state form is the regular one.)
- The paper takes no position for the reservoir pressure or the tank; ``P_res`` is one.
- Table 1's ``D_p = 3.5e-6`` ("m^3") is read per revolution (3.5 cm^3/rev) and stored
  per radian, so that (9) holds with ``omega`` in rad/s (see :data:`PARAMETER_SOURCES`).
- (3) uses ``v_st`` in both terms, as printed; (12) has a ``v_cl`` that is never given.
- There is no air-release model: the floor is the vapour pressure. Without the floor a
  12 kN step load drives the rod chamber to -3.5 MPa gauge; in normal operation the
  floor is not reached: at full pump speed the suction line sits 13 kPa below the
  reservoir (61 kPa in the transient of a step from rest to full speed, still 40 kPa
  absolute).

The paper model
---------------
``PAPER_A`` is the printed ``A_k`` of (16) (section 4.3.1), ``PAPER_C`` = ``C_k``,
``PAPER_FS`` = ``F_s`` of (34), ``PAPER_TS`` the sampling time; ``PAPER_SIGMA``,
``PAPER_H``, ``PAPER_Q_N``, ``PAPER_P_N``, ``PAPER_F_N``, ``PAPER_L1``, ``PAPER_L`` are the
observer matrices printed for Theorem 2, (45)-(46). They are transcribed, not trusted:
see :ref:`theory-ill-posed` (``P_n`` is singular, ``F_n`` is not Schur stable, ``L = 0``).

References
----------
The paper: "Sensor Fault-Tolerant Control Design for Mini Motion Package
Electro-Hydraulic Actuator", section 2, eqs (1)-(16), Table 1 and section 4.3.1.

Layout
------
The package is split by concern; every public name is re-exported here, so that
``sftc.plants.mmp.X`` is the one path to use. ``_parameters`` (:class:`MMPParameters`,
:data:`PARAMETER_SOURCES`, the signal names), ``_physics`` (eqs (1)-(11)),
``_stepping`` (the SDIRK2/RK4 steppers, :class:`MMPDiscrete`), ``_kernels`` (their
compiled numba form), ``_linear`` (rest states, linearisation), ``_paper`` (the paper
model (16)); ``_numerics`` holds the numerical constants the numpy and compiled
steppers share, so that no module imports another in a circle.
"""

from . import _paper, _parameters, _stepping
from ._linear import linearize_mmp, mmp_equilibrium
from ._paper import (mmp_paper_disturbance_matrix, mmp_paper_formula_model,
                     mmp_paper_gammas, mmp_paper_model)
from ._parameters import MMPParameters
from ._plant import DISTURBANCE_FORCE, K_V, X0_MM, MMPPlant
from ._physics import (mmp_chamber_pressures, mmp_jacobian, mmp_physical_model, mmp_rhs,
                       mmp_valve_flows)
from ._stepping import MMPDiscrete, mmp_step

__all__ = [
    "MMPParameters",
    "MMPPlant",
    "K_V",
    "X0_MM",
    "DISTURBANCE_FORCE",
    "PARAMETER_SOURCES",
    "STATE_NAMES",
    "INPUT_NAMES",
    "OUTPUT_NAMES",
    "DEFAULT_SUBSTEPS",
    "DEFAULT_METHOD",
    "DEFAULT_MAX_HALVINGS",
    "mmp_valve_flows",
    "mmp_chamber_pressures",
    "mmp_rhs",
    "mmp_jacobian",
    "mmp_physical_model",
    "mmp_step",
    "MMPDiscrete",
    "mmp_equilibrium",
    "linearize_mmp",
    "mmp_paper_model",
    "mmp_paper_disturbance_matrix",
    "mmp_paper_gammas",
    "mmp_paper_formula_model",
    "PAPER_TS",
    "PAPER_A",
    "PAPER_B",
    "PAPER_C",
    "PAPER_FS",
    "PAPER_SIGMA",
    "PAPER_H",
    "PAPER_Q_N",
    "PAPER_P_N",
    "PAPER_L1",
    "PAPER_L",
    "PAPER_F_N",
    "PAPER_LMI_SCALARS",
]

# The public constants, with the doc comments Sphinx reads from this module.

#: State names of the physical model, in order.
STATE_NAMES = _parameters.STATE_NAMES
#: Input names of the physical model, in order.
INPUT_NAMES = _parameters.INPUT_NAMES
#: Selectable outputs of the physical model and the state each one reads.
OUTPUT_NAMES = _parameters.OUTPUT_NAMES
#: Where each value of :class:`MMPParameters` comes from (Table 1, or why it was assumed).
PARAMETER_SOURCES = _parameters.PARAMETER_SOURCES
#: Default number of internal sub-steps per 1 ms sample, see :func:`mmp_step`.
DEFAULT_SUBSTEPS = _stepping.DEFAULT_SUBSTEPS
#: Default sub-step scheme of :func:`mmp_step` (L-stable SDIRK of order 2).
DEFAULT_METHOD = _stepping.DEFAULT_METHOD
#: Default number of times :func:`mmp_step` may halve a sub-step whose Newton iteration
#: does not converge (step-size control) before it fails.
DEFAULT_MAX_HALVINGS = _stepping.DEFAULT_MAX_HALVINGS
#: Sampling time of the paper [s].
PAPER_TS = _paper.PAPER_TS
#: ``A_k`` of (16) as printed in section 4.3.1 (not what (16) gives with Table 1).
PAPER_A = _paper.PAPER_A
#: ``B_k`` as printed (zero: the loop would be uncontrollable).
PAPER_B = _paper.PAPER_B
#: ``C_k`` as printed.
PAPER_C = _paper.PAPER_C
#: Sensor-fault matrix ``F_s`` of (34).
PAPER_FS = _paper.PAPER_FS
#: ``Sigma`` of (26)-(28), transcribed.
PAPER_SIGMA = _paper.PAPER_SIGMA
#: ``H`` of (26)-(28), transcribed.
PAPER_H = _paper.PAPER_H
#: ``Q_n`` of (45), transcribed.
PAPER_Q_N = _paper.PAPER_Q_N
#: ``P_n`` of (45), transcribed (singular: rows 1 and 4 are equal).
PAPER_P_N = _paper.PAPER_P_N
#: ``L_1`` of the observer, transcribed (a 4 x 1 matrix).
PAPER_L1 = _paper.PAPER_L1
#: ``L = L_1 + L_2``, transcribed (numerically zero).
PAPER_L = _paper.PAPER_L
#: ``F_n`` of the observer, transcribed.
PAPER_F_N = _paper.PAPER_F_N
#: Positive scalars of the LMI design, section 4.3.1.
PAPER_LMI_SCALARS = _paper.PAPER_LMI_SCALARS
