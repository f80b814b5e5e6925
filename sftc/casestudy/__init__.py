"""The MMP case study: the paper's scenario on four configurations, with and without SFTC.

Configurations (:doc:`/casestudy`):

``paper``
    The paper's printed model A_k (with the input in the position row, B = [Ts K_v, 0,
    0]^T, K_v = 20; :ref:`casestudy-departures`), one position sensor, the paper's printed gain L1 through
    :func:`sftc.observer_from_gain` (not certified: F keeps the eigenvalue 1), the exact
    model and a known initial state. This is what the paper simulated.
``paper-mismatch``
    The physical actuator of :mod:`sftc.plants.mmp` simulated, the paper's observer and
    PID. The one-sensor observer runs open loop on a model that is not the plant.
``dual-sensor``
    The physical actuator with dual-redundant position sensors (common on safety-critical
    actuators), the paper's fault on sensor 0, sensor 1 healthy. The observer is designed
    and certified by :func:`sftc.design_uio` on a reduced linearisation of the physical
    model at x_p = 1.5 mm (see :func:`dual_sensor_model`).
``triplex``
    The physical actuator with three position sensors and 2 um noise; the paper's fault
    lands on a sensor drawn with the seed, which the bank of :mod:`sftc.casestudy.triplex` isolates
    and compensates (:func:`sftc.isolability`: two sensors cannot be told apart, three
    can).

Units and conventions shared by all (departures from the paper, which gives none):

- position in mm (the paper's tables are in mm; the reference (57) is 0.5-2.5 mm);
- the controller output is the paper model's input u; on the physical plant it drives the
  pump at ``omega = K_u u`` with ``K_u = K_v A_h / (1000 D_p)`` (46.7 rad/s per unit), so
  that the loop gain matches the paper model's (piston speed K_v u mm/s) and the paper's
  PID gains apply unchanged;
- the disturbance: the paper's d_k = 0.0045 U[0,1) enters the paper model through
  Dd = [0 0 1]^T; on the physical plant it is applied as a force of 1000 d_k newtons
  (0 to 4.5 N, about 6 % of the Coulomb friction);
- the initial state is at rest on the reference, x_p = 1.5 mm, and the observer starts at
  the true (model) state with zero fault estimate, as in the paper;
- the threshold of (56) is :data:`THRESHOLD` (0.05 mm) and the switch is
  driven by the fault-sensitive residual ``y - C xhat`` (the literal residual (55) is
  blind for the paper's observer, see :mod:`sftc.detection`).

The package: :mod:`~sftc.casestudy.models` (conventions, the dual-sensor model),
:mod:`~sftc.casestudy.scenario` (reference (57), fault (58), disturbance),
:mod:`~sftc.casestudy.configurations` (build and run the configurations),
:mod:`~sftc.casestudy.triplex` (the three-sensor isolation case),
:mod:`~sftc.casestudy.theorem2` (does Theorem 2 apply to the MMP?) and
:mod:`~sftc.casestudy.reproduce` (``sftc reproduce``). The library never imports it.
"""

from . import models as _models
from .configurations import (build_configuration, position_estimate, run_case_study,
                             run_configuration)
from .models import DUAL_REGION, RUNS, X0_MM, Configuration, MMPPlant, dual_sensor_model

# MMPPlant is documented with the plant, sftc.plants.mmp; it is here for the case study's
# scripts
__all__ = ["CONFIGURATIONS", "build_configuration", "run_configuration", "run_case_study",
           "PAPER_VALUES", "dual_sensor_model", "K_V", "DISTURBANCE_FORCE",
           "THRESHOLD", "position_estimate", "Configuration"]

# The public constants, with the doc comments Sphinx reads from this module.

#: Names of the case-study configurations, in the order of the documentation.
CONFIGURATIONS = _models.CONFIGURATIONS
#: The paper's Tables 2 and 3 as printed: e_ckmax [mm] and performance [%] per window.
PAPER_VALUES = _models.PAPER_VALUES
#: Velocity gain of the paper model's input row, mm/s per unit of u.
K_V = _models.K_V
#: Load force in newtons per unit of the paper's disturbance d.
DISTURBANCE_FORCE = _models.DISTURBANCE_FORCE
#: Threshold k of (56) of the case study, in mm (a property of this plant and scenario).
THRESHOLD = _models.THRESHOLD
