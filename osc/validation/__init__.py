"""Validation in MuJoCo (needs MuJoCo; the controller does not): the closed-loop harness
(:mod:`~osc.validation.harness`), fault injection (:mod:`~osc.validation.faults`), the scenarios that
check each controller against its closed-form prediction (:mod:`~osc.validation.scenarios`), shared
metrics (:mod:`~osc.validation.metrics`) and plots (:mod:`~osc.validation.plots`)."""
