"""Fault scenarios: the Panda presses ``f_d`` on a table while something goes wrong.

Common setup: the tool (1 cm sphere at ``panda_hand_tcp``, pointing down) starts ``gap``
above a compliant table of stiffness ``k_e``; a :class:`~tasks.HybridTask` applies ``f_d``
along −z with the explicit PI force law (runaway protection on) and holds its x–y position
and orientation; posture and torque limits complete the stack (as ``panda-force-pi``).
The force ``f`` in the metrics is MuJoCo's normal contact force on the table. Each
scenario's faults come from :mod:`osc.validation.faults` or the harness (``delay``); the controller is
the one of the fault-free runs.

* ``fault-contact-loss`` — the table vanishes at ``t_loss`` = 1 s (its face stops colliding); 3 s run.
  Pass: [max_speed] along the push after the loss ≤ ``speed_limit``; the task reports
  ``no_contact`` ([no_contact_reported] = 1); [travel] after the loss ≤ ``search_distance``
  (3 cm) + 1 cm; [final_speed] < 1 mm/s; [force_before] (last 0.1 s before the loss)
  within 2 % of ``f_d``.
* ``fault-sensor`` — white noise σ = ``noise`` on each F/T force axis and a ``dropout``-long
  NaN dropout at ``t_dropout``. Pass: mean force error [e_mean] < 2 % of ``f_d`` after
  ``settle``; [force_std] ≤ ``force_kp · noise`` (the noise must not be amplified: the law's
  proportional path passes ``K_P σ``, the robot and table filter it further); [dropout_dev] = max |f − f_d| from the dropout to
  0.1 s after it < 10 % of ``f_d``; no safe hold ([hold_ticks] = 0); [dropped_ticks] =
  dropout / dt (the dropout happened).
* ``fault-mass`` — the controller's model has its link masses (``part=links``) or the F/T
  payload's (``part=payload``) wrong by ``error`` (±20 %), with the controller's disturbance
  observer (``observer`` = 30 1/s). The payload error biases the wrench compensation by
  ``error · m_p g`` along the push; the force task tares that bias at the start of its search
  (``tare``), so the steady force is ``f_d`` ([f_ss], within 1 % of ``f_d``; without the tare
  ``f_d − error · m_p g``). The observer takes the link-mass error out of the x–y position loop
  (a PD: without it its offset scales with ``error · ‖J M⁻¹ g‖ / K_P``, ≈ 5 mm at 20 %);
  [pos_err] ≤ 1 cm after ``settle``.
* ``fault-delay`` — ``delay`` ticks of actuation delay (1 or 2), on a 20000 N/m table.
  Pass: [e_ss] < 1 % of ``f_d``; [oscillation] (half peak-to-peak over the last 0.5 s) < 2 %.
* ``fault-stiff`` — a very stiff table (``k_e`` = 1e5 N/m), approached with twice the motion
  damping (200 1/s: half the approach speed, else the impact overshoots ≈ 95 % and
  bounces once). Pass: [e_ss] < 1 % of ``f_d``, [oscillation] < 2 %,
  [contact_lost_ticks] after the first contact = 0, impact [overshoot] ≤ 50 %.
* ``fault-push`` — while in contact, an unmeasured push of ``force`` [N] along +y on the elbow
  (``panda_link4``, before the wrist sensor) for ``push_duration``. Pass:
  [contact_lost_ticks] = 0; [force_dev] = max |f − f_d| during and after the push < 10 % of
  ``f_d``; [force_final] within 1 % of ``f_d`` over the last 0.3 s; [pos_dev] x–y < 5 mm;
  [pos_final] < 0.5 mm.

Every scenario also checks [max_torque_ratio] ≤ 1 (the QP's torque, before the clamp, inside the limits).
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

import robots
from osc.validation.faults import Push, SensorFaults, with_mass_error
from osc.validation.metrics import (
    HOLD,
    contact_lost_ticks,
    fallback_ticks,
    lost_after_first_contact,
    max_torque_ratio,
    runaway_metrics,
    steady_force_metrics,
)

from .base import ANY, MIN_WINDOW_TICKS, NONNEGATIVE, POSITIVE, Bounds, Metric, Param, Scenario, Setup, register
from .common import AVERAGE
from .panda_force import _COMMON, pressing

#: every fault scenario's parameters: the pressing ones on a 5000 N/m table
_FAULT = {**_COMMON, "k_e": Param(5000.0, "N/m", "table stiffness", bounds=POSITIVE)}


def _xy_error(log, pose, mask) -> np.ndarray:
    return np.linalg.norm(log.extra["tool_pos"][mask, :2] - pose.translation[:2], axis=1)


@register
class FaultContactLoss(Scenario):
    name = "fault-contact-loss"
    description = "the table is removed in the middle of a force task: speed limit, stop, no-contact report"
    default_duration = 3.0
    params: ClassVar[dict] = {
        **_FAULT,
        "t_loss": Param(1.0, "s", "the table vanishes at this time (force_before: the 0.1 s before it)",
                        bounds=Bounds.at_least(0.1)),
        "search_distance": _FAULT["search_distance"].with_default(0.03),
    }

    def min_duration(self, p: dict) -> float:
        # after the loss, the search cannot stop before search_distance at speed_limit
        return p["t_loss"] + p["search_distance"] / p["speed_limit"]

    def setup(self, p: dict, duration: float) -> Setup:
        x = pressing(p, velocity=True)

        def hook(t, _ctrl):
            if t >= p["t_loss"] and x.sim.model.geom_contype[x.table.geom_id]:
                x.table.set_enabled(x.sim.model, False)

        return x.setup(hook, context={"task": x.task})

    def evaluate(self, st: Setup, log, p: dict) -> dict:
        after = log.after(p["t_loss"])
        before = (log.t >= p["t_loss"] - 0.1) & ~after
        z = log.extra["tool_pos"][:, 2]
        z_loss = z[after][0]
        f_before = float(np.mean(log.surface_force[before, 0]))
        return {
            "force_before": Metric(f_before, p["f_d"], 0.02, "rel", "N"),
            "travel": Metric(float(z_loss - np.min(z[after])), p["search_distance"] + 0.01, 0.0, "le", "m"),
            **runaway_metrics(log, st.context["task"], p["speed_limit"], after),
            "max_torque_ratio": max_torque_ratio(log),
        }


@register
class FaultSensor(Scenario):
    name = "fault-sensor"
    description = "F/T force noise (σ = 0.5 N) and a 50 ms dropout (NaN readings) while pressing"
    default_duration = 2.5
    params: ClassVar[dict] = {
        **_FAULT,
        "noise": Param(0.5, "N", "σ of the white noise on each F/T force axis", bounds=NONNEGATIVE),
        "t_dropout": Param(1.5, "s", "dropout start", bounds=NONNEGATIVE),
        "dropout": Param(0.05, "s", "dropout duration (every reading NaN)", bounds=NONNEGATIVE),
        "settle": Param(0.8, "s", "metrics start here", bounds=NONNEGATIVE),
        "seed": Param(0, "", "noise seed", bounds=Bounds.at_least(0)),
    }

    def min_duration(self, p: dict) -> float:
        # the metrics from settle, and the dropout with the 0.1 s after it
        return max(p["settle"] + MIN_WINDOW_TICKS * p["dt"], p["t_dropout"] + p["dropout"] + 0.1)

    def setup(self, p: dict, duration: float) -> Setup:
        faults = SensorFaults(force_std=p["noise"], dropouts=[(p["t_dropout"], p["dropout"])], seed=p["seed"])
        return pressing(p).setup(sensors=faults, context={"faults": faults})

    def evaluate(self, st: Setup, log, p: dict) -> dict:
        f_d = p["f_d"]
        f = log.surface_force[:, 0]
        mask = log.after(p["settle"])
        window = log.after(p["t_dropout"]) & (log.t < p["t_dropout"] + p["dropout"] + 0.1)
        return {
            "e_mean": Metric(abs(float(np.mean(f[mask])) - f_d), 0.0, 0.02 * f_d, "abs", "N"),
            "force_std": Metric(float(np.std(f[mask])), p["force_kp"] * p["noise"], 0.0, "le", "N"),
            "dropout_dev": Metric(float(np.max(np.abs(f[window] - f_d))), 0.0, 0.1 * f_d, "abs", "N"),
            "hold_ticks": Metric(float(fallback_ticks(log, HOLD)), 0.0, 0.0, "abs", "ticks"),
            "dropped_ticks": Metric(float(st.context["faults"].dropped), round(p["dropout"] / p["dt"]), 1.0, "abs",
                                    "ticks"),
            "max_torque_ratio": max_torque_ratio(log),
        }


@register
class FaultMass(Scenario):
    name = "fault-mass"
    description = "±20 % error in the link or payload masses of the controller's model while pressing"
    default_duration = 2.0
    params: ClassVar[dict] = {
        **_FAULT,
        "error": Param(0.2, "", "relative mass error of the controller's model (+0.2 = 20 % too heavy)",
                       bounds=Bounds.above(-1.0)),
        "part": Param("links", "", "which masses are wrong", ("links", "payload")),
        # the controller's disturbance observer takes the link-mass error (without it, +20 % lifts the tool
        # off its search: the gravity it over-compensates outweighs the search push)
        "observer": Param(30.0, "1/s", "K_O of the controller's disturbance observer (0: none)",
                          bounds=NONNEGATIVE),
        "settle": Param(1.0, "s", "metrics start here", bounds=NONNEGATIVE),
        "average": AVERAGE,
    }

    def setup(self, p: dict, duration: float) -> Setup:
        believed = with_mass_error(robots.load("panda"), p["error"], p["part"])
        x = pressing(p, controller_robot=believed)
        return x.setup(context={"pose": x.pose})

    def evaluate(self, st: Setup, log, p: dict) -> dict:
        f_d = p["f_d"]
        # the payload's weight error biases the compensated reading by error · m_p g; the force task tares it away
        # before the contact (tare_filter), so the steady force is f_d (without the tare: f_d − error · m_p g)
        f_pred = f_d
        ss = log.last(p["average"])
        mask = log.after(p["settle"])
        return {
            "f_ss": Metric(float(np.mean(log.surface_force[ss, 0])), f_pred, 0.01 * f_d, "abs", "N"),
            "pos_err": Metric(float(np.max(_xy_error(log, st.context["pose"], mask))), 1e-2, 0.0, "le", "m"),
            "max_torque_ratio": max_torque_ratio(log),
        }


@register
class FaultDelay(Scenario):
    name = "fault-delay"
    description = "one or two ticks of actuation delay while pressing on a 20000 N/m table"
    default_duration = 2.5
    params: ClassVar[dict] = {
        **_FAULT,
        "k_e": Param(20000.0, "N/m", "table stiffness", bounds=POSITIVE),
        "delay": Param(1, "ticks", "actuation delay", (0, 1, 2)),
        "average": AVERAGE,
    }

    def setup(self, p: dict, duration: float) -> Setup:
        return pressing(p).setup(delay=p["delay"])

    def evaluate(self, st: Setup, log, p: dict) -> dict:
        return {**steady_force_metrics(log, p["f_d"], p["average"], 0.02), "max_torque_ratio": max_torque_ratio(log)}


@register
class FaultStiff(Scenario):
    name = "fault-stiff"
    description = "explicit PI force control on a very stiff table (k_e = 1e5 N/m)"
    default_duration = 2.5
    params: ClassVar[dict] = {
        **_FAULT,
        "k_e": Param(1e5, "N/m", "table stiffness", bounds=POSITIVE),
        # a slower approach (terminal speed F_cmd / (Λ · damping)) keeps the impact small
        "force_damping": _FAULT["force_damping"].with_default(200.0),
        "average": AVERAGE,
    }

    def setup(self, p: dict, duration: float) -> Setup:
        return pressing(p).setup()

    def evaluate(self, st: Setup, log, p: dict) -> dict:
        f = log.surface_force[:, 0]
        overshoot = (float(np.max(f)) - p["f_d"]) / p["f_d"]
        return {
            **steady_force_metrics(log, p["f_d"], p["average"], 0.02),
            "contact_lost_ticks": Metric(lost_after_first_contact(f), 0.0, 0.0, "abs", "ticks"),
            "overshoot": Metric(overshoot, 0.5, 0.0, "le", ""),
            "max_torque_ratio": max_torque_ratio(log),
        }


@register
class FaultPush(Scenario):
    name = "fault-push"
    description = "an unmeasured push on the elbow while pressing: contact kept, force and position recover"
    default_duration = 2.5
    params: ClassVar[dict] = {
        **_FAULT,
        "force": Param(20.0, "N", "push along +y on the elbow (panda_link4): Push.force's y", aliases=("push",),
                       bounds=ANY),
        "body": Param("panda_link4", "", "pushed body"),
        "t_push": Param(1.0, "s", "push start (contact_lost_ticks counts from 0.5 s before it)",
                        bounds=Bounds.at_least(0.5)),
        "push_duration": Param(0.2, "s", "push duration", bounds=NONNEGATIVE),
    }

    def min_duration(self, p: dict) -> float:
        # force_final and pos_final: the last 0.3 s of the run, after the push
        return p["t_push"] + p["push_duration"] + 0.3

    def setup(self, p: dict, duration: float) -> Setup:
        x = pressing(p)
        push = Push(p["body"], (0.0, p["force"], 0.0), p["t_push"], p["push_duration"])

        def hook(t, _ctrl):
            push.apply(x.sim, t)

        return x.setup(hook, context={"pose": x.pose})

    def evaluate(self, st: Setup, log, p: dict) -> dict:
        f_d = p["f_d"]
        f = log.surface_force[:, 0]
        during = log.after(p["t_push"])
        contact = log.after(p["t_push"] - 0.5)
        final = log.last(0.3)
        xy = _xy_error(log, st.context["pose"], during)
        return {
            "contact_lost_ticks": Metric(contact_lost_ticks(f, contact), 0.0, 0.0, "abs", "ticks"),
            "force_dev": Metric(float(np.max(np.abs(f[during] - f_d))), 0.0, 0.1 * f_d, "abs", "N"),
            "force_final": Metric(float(np.mean(f[final])), f_d, 0.01, "rel", "N"),
            "pos_dev": Metric(float(np.max(xy)), 5e-3, 0.0, "le", "m"),
            "pos_final": Metric(float(xy[-1]), 5e-4, 0.0, "le", "m"),
            "max_torque_ratio": max_torque_ratio(log),
        }
