"""The UIO bank: one certified UIO per sensor-fault hypothesis (generalised scheme).

:func:`design_uio_bank` designs member i by :func:`sftc.design_uio` with ``Fs = Fs_i``;
:class:`UIOBank` runs them side by side, whitens their residuals (55) with the exact
residual covariance (:mod:`sftc.residual_tests`), tests them (chi2 / CUSUM / GLR at a
stated false-alarm rate) and decides per sample which hypothesis is isolated
(:func:`sftc.isolation.decide`). Isolability, the structural question of whether the
hypotheses can be told apart at all, is :func:`sftc.isolability`
(:mod:`sftc.isolation`).

Every design reports ``bank.fault_to_noise_gap`` (:func:`fault_to_noise_gap`: per pair,
the fault sensitivity ``H_-`` over the noise gain H_inf); ``objective="isolation"`` chooses
the candidate region, and per member the gain (the LMIs' or a regional Riccati gain of
``_gains``), that maximise the worst pair's gap (:class:`DesignSearch`). The
joint GLR (``test="glr"``) and the isolation margins of :func:`isolability` are
:mod:`sftc.bank.joint`.

The package: ``_uiobank`` (:class:`UIOBank`, :class:`BankEstimate`), ``_detector`` (the
bank's test and its control-system form), ``_design`` (:func:`design_uio_bank`), ``_gains`` (the
regional Riccati gains it compares with the LMIs'), ``_gap``
(:func:`fault_to_noise_gap`), ``joint`` (the joint GLR) and ``_margin``
(:func:`isolability`).
"""

from ._design import DesignCandidate, DesignSearch, design_uio_bank
from ._gap import FaultToNoiseGap, fault_to_noise_gap
from ._margin import isolability
from ._uiobank import BankEstimate, UIOBank

__all__ = ["design_uio_bank", "UIOBank", "BankEstimate", "FaultToNoiseGap",
           "fault_to_noise_gap", "DesignSearch", "DesignCandidate", "isolability"]
