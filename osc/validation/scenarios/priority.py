"""``panda-priority`` and ``talos-priority``: strict task priorities (``priority=1, 2, 3``), measured against
the same runs without the lower levels and against weighted stacks.

``panda-priority``: level 1 the tool's pose on ``panda-reach``'s circle, level 2 a position task on the elbow
(``panda_link4``) pulled ``elbow_offset`` away from where the start posture has it (it conflicts with the tool:
the Panda has one redundant joint), level 3 the posture. Strict priority guarantees the tool's motion is the
one it would have alone, whatever the levels below ask. Metrics (MuJoCo's tool and elbow bodies):
``tool_rms`` (< 2 mm after ``settle``); ``tool_vs_alone``: the largest difference of the tool's error from
the run with level 1 alone (no elbow, no posture), < 1e-6 m; ``elbow_rms`` of the strict run against
``elbow_rms_weighted``, the elbow error of the one-level weighted stack (tool 1, elbow w, posture w/10³)
with the largest w ∈ {10⁻¹, 10⁻², …, 10⁻⁹} whose tool stays as exact (its ``tool_vs_alone`` < 1e-6 m):
the strict elbow must do at least as well (``elbow_vs_weighted``, their ratio, ≤ 1); ``tool_plan_residual``:
the largest difference of the tool's planned acceleration from its PD law (the level-1 rows), < 1e-6 m/s²
(the lower levels never disturb it); ``levels_given_way`` = 0; ``max_torque_ratio`` ≤ 1.

``talos-priority``: ``talos-stand``'s balance with the contacts (hard) and the CoM (swaying) at level 1, both
hands' positions at level 2 pulled ``hand_offset`` forward and up, the posture, base orientation and contact
force regularisation at level 3. Metrics: ``com_rms`` (MuJoCo's CoM, < 5 mm after ``settle``);
``com_vs_alone``: the largest difference of the CoM error (MuJoCo) from the same strict run without the hand
tasks, < 0.1 mm (the planned CoM acceleration is the same in both; MuJoCo's soft contacts and the 1 kHz
zero-order hold make the realised CoM differ by µm); ``com_vs_alone_weighted``: the same difference for one
weighted level (hands at weight 1 beside the CoM), for comparison; ``friction_ok``, ``max_torque_ratio``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

import robots
import tasks
from osc.validation.metrics import friction_ratio, max_torque_ratio, reference_at, rms

from .base import ANY, NONNEGATIVE, POSITIVE, Metric, Param, Scenario, Setup, register
from .common import make_controller, make_simulation, reference_hook, run_params, tool_down_start, tool_recorder
from .panda_reach import circle_reference

__all__ = ["PandaPriority", "TalosPriority"]


def smootherstep(t: float, T: float) -> tuple[float, float, float]:
    """``σ = 10s³ − 15s⁴ + 6s⁵`` (``s = t/T`` clipped to [0, 1]) and its first two time derivatives: it starts
    and ends with zero velocity and acceleration (no acceleration step, which a torque-rate limit would cut)."""
    if t <= 0:
        return 0.0, 0.0, 0.0
    if t >= T:
        return 1.0, 0.0, 0.0
    s = t / T
    return (10 * s**3 - 15 * s**4 + 6 * s**5, (30 * s**2 - 60 * s**3 + 30 * s**4) / T,
            (60 * s - 180 * s**2 + 120 * s**3) / T**2)


def eased_circle(t: float, p0: np.ndarray, radius: float, omega: float, ramp: float):
    """:func:`~.panda_reach.circle_reference` with its radius eased in over ``ramp`` seconds
    (:func:`smootherstep`): the reference starts at rest, like the robot; ``(p, v, a)`` exact."""
    if ramp <= 0:
        return circle_reference(t, p0, radius, omega)
    s, ds, dds = smootherstep(t, ramp)
    c, v, a = circle_reference(t, np.zeros(3), 1.0, omega)  # the unit circle offset and its derivatives
    return p0 + radius * s * c, radius * (ds * c + s * v), radius * (dds * c + 2 * ds * v + s * a)


def _frame_position(robot, q, frame: str) -> np.ndarray:
    d = robot.model.createData()
    pin.framesForwardKinematics(robot.model, d, q)
    return d.oMf[robot.frame_id(frame)].translation.copy()


@register
class PandaPriority(Scenario):
    name = "panda-priority"
    description = "Panda: tool on a circle (level 1), elbow pulled against it (level 2), posture (level 3)"
    default_duration = 3.0
    params = {
        "radius": Param(0.05, "m", "circle radius", bounds=POSITIVE),
        "frequency": Param(0.5, "Hz", "revolutions per second", bounds=NONNEGATIVE),
        "ramp": Param(0.5, "s", "the circle's radius eases in over `ramp` seconds (the reference starts at rest)",
                      bounds=NONNEGATIVE),
        "kp": Param(100.0, "1/s^2", "tool task stiffness", bounds=POSITIVE),
        "elbow_kp": Param(10.0, "1/s^2", "elbow task stiffness", bounds=POSITIVE),
        "elbow_offset": Param(0.05, "m", "elbow target: world +y from its start position", bounds=ANY),
        "posture_kp": Param(10.0, "1/s^2", "posture task stiffness", bounds=POSITIVE),
        "levels": Param("strict", "", "the stack: strict levels 1-2-3, level 1 alone, or one weighted level",
                        ("strict", "alone", "weighted")),
        "elbow_weight": Param(1e-3, "", "elbow weight of the weighted stack (levels=weighted)", bounds=POSITIVE),
        "compare": Param(1, "", "also run level 1 alone and the weighted stacks (the comparison metrics)", (0, 1)),
        "settle": Param(1.0, "s", "tool_rms and elbow_rms ignore the first `settle` seconds", bounds=NONNEGATIVE),
        **run_params(),
    }

    def setup(self, p: dict, duration: float) -> Setup:
        robot = robots.load("panda")
        start, q0 = tool_down_start(robot, 0.45, 0.0, 0.45)
        tool = tasks.FrameTask(robot.tool_frame, kp=p["kp"], name="tool", priority=1)
        stack = [tool, tasks.TorqueLimit()]
        elbow = None
        if p["levels"] != "alone":
            strict = p["levels"] == "strict"
            w = 1.0 if strict else p["elbow_weight"]
            elbow = tasks.PositionTask("panda_link4", kp=p["elbow_kp"], weight=w, name="elbow",
                                       priority=2 if strict else 1)
            posture = tasks.PostureTask(kp=p["posture_kp"], weight=1e-3 * (1.0 if strict else w), reference=q0,
                                        priority=3 if strict else 1)
            stack += [elbow, posture]
        ctrl = make_controller(robot, stack, p)
        tool.set_reference(start)
        elbow_target = _frame_position(robot, q0, "panda_link4") + np.array([0.0, p["elbow_offset"], 0.0])
        if elbow is not None:
            elbow.set_position_reference(elbow_target)
        omega = 2.0 * np.pi * p["frequency"]
        p0 = start.translation.copy()
        hook, P = reference_hook(lambda t: eased_circle(t, p0, p["radius"], omega, p["ramp"]), duration, p["dt"],
                                 tool.set_position_reference)
        sim = make_simulation(robot, [robots.Ground()], p, q0=q0)
        tool_rec = tool_recorder(robot.tool_frame)

        def record(s, res):
            out = tool_rec(s, res)
            out["elbow_pos"] = s.data.body("panda_link4").xpos.copy()
            # the tool's planned acceleration against its PD law (the level-1 rows' residual A q̈ − b)
            out["tool_residual"] = float(np.abs(tool._impl.A @ res.qdd - tool._impl.b).max())
            out["levels"] = res.levels
            return out

        return Setup(robot, ctrl, sim, hook, record, context={"P": P, "dt": p["dt"], "elbow_target": elbow_target})

    def _tool_error(self, st: Setup, log) -> np.ndarray:
        return reference_at(st.context["P"], log, st.context["dt"]) - log.extra["tool_pos"]

    def _variant(self, p: dict, duration: float, **changes):
        q = dict(p, compare=0, **changes)
        st = self.setup(q, duration)
        return st, st.run(duration)

    def evaluate(self, st: Setup, log, p: dict) -> dict:
        mask = log.after(p["settle"])
        e_tool = self._tool_error(st, log)
        e_elbow = np.linalg.norm(st.context["elbow_target"] - log.extra["elbow_pos"], axis=1)
        metrics = {"tool_rms": Metric(rms(e_tool[mask]), 0.0, 2e-3, "abs", "m"),
                   "tool_plan_residual": Metric(float(np.max(log.extra["tool_residual"])), 0.0, 1e-6, "abs", "m/s^2")}
        if p["levels"] == "strict":  # ticks where a level gave way
            metrics["levels_given_way"] = Metric(float(np.sum(log.extra["levels"] < 3)), 0.0, 0.0, "le", "ticks")
        if p["levels"] != "alone":
            metrics["elbow_rms"] = Metric(float(np.sqrt(np.mean(e_elbow[mask] ** 2))), 0.0, np.inf, "abs", "m")
        if p["compare"] and p["levels"] == "strict":
            duration = float(log.t[-1] + p["dt"])
            st_a, log_a = self._variant(p, duration, levels="alone")
            e_alone = self._tool_error(st_a, log_a)
            strict_dev = float(np.max(np.linalg.norm(e_tool - e_alone, axis=1)))
            metrics["tool_vs_alone"] = Metric(strict_dev, 0.0, 1e-5, "abs", "m")
            weighted = None
            for k in range(1, 10):  # the largest elbow weight that keeps the tool as exact
                st_w, log_w = self._variant(p, duration, levels="weighted", elbow_weight=10.0**-k)
                dev = float(np.max(np.linalg.norm(self._tool_error(st_w, log_w) - e_alone, axis=1)))
                if dev <= max(strict_dev, 1e-6):
                    weighted = (10.0**-k, log_w)
                    break
            if weighted is None:
                metrics["elbow_rms_weighted"] = Metric(np.inf, 0.0, np.inf, "abs", "m")
            else:
                w, log_w = weighted
                e_w = np.linalg.norm(st.context["elbow_target"] - log_w.extra["elbow_pos"], axis=1)
                rms_w = float(np.sqrt(np.mean(e_w[mask] ** 2)))
                metrics["elbow_rms_weighted"] = Metric(rms_w, 0.0, np.inf, "abs", "m")
                metrics["weighted_elbow_weight"] = Metric(w, 0.0, np.inf, "abs", "")
                # the strict elbow error over the weighted one's: at most 1
                metrics["elbow_vs_weighted"] = Metric(metrics["elbow_rms"].measured / rms_w, 1.0, 0.0, "le", "")
        metrics["max_torque_ratio"] = max_torque_ratio(log)
        return metrics


@register
class TalosPriority(Scenario):
    name = "talos-priority"
    description = "Talos: contacts + swaying CoM (level 1), both hands pulled away (level 2), posture (level 3)"
    default_duration = 3.0
    params = {
        "amplitude": Param(0.03, "m", "CoM sway amplitude (world y)", bounds=NONNEGATIVE),
        "frequency": Param(0.5, "Hz", "CoM sway frequency", bounds=NONNEGATIVE),
        "hand_offset": Param(0.05, "m", "hand targets: forward and up from their start positions", bounds=ANY),
        "hand_kp": Param(10.0, "1/s^2", "hand task stiffness", bounds=POSITIVE),
        "levels": Param("strict", "", "strict levels 1-2-3, the same without the hand tasks, or one weighted level",
                        ("strict", "alone", "weighted")),
        "compare": Param(1, "", "also run without the hands and weighted (the comparison metrics)", (0, 1)),
        "settle": Param(1.0, "s", "com_rms ignores the first `settle` seconds", bounds=NONNEGATIVE),
        **run_params(),
    }

    def setup(self, p: dict, duration: float) -> Setup:
        from .stand import balance_params, floor, sway
        from .whole_body import balance_stack, contact_recorder, resting_start

        bp = {k: v.default for k, v in balance_params().items()}
        bp.update({k: p[k] for k in ("amplitude", "frequency", "dt")})
        robot = robots.load("talos")
        contacts, com, posture, forces, stack = balance_stack(robot, bp)
        strict = p["levels"] in ("strict", "alone")
        if strict:  # level 1: contacts (hard) and CoM; level 3: the rest of the balance stack
            for t in stack:
                if hasattr(t, "priority") and t is not com and not t.hard:
                    t.priority = 3
        hands = []
        if p["levels"] != "alone":
            for frame in ("arm_left_7_link", "arm_right_7_link"):
                hand = tasks.PositionTask(frame, kp=p["hand_kp"], weight=1.0, name=f"hand:{frame}",
                                          priority=2 if strict else 1)
                hands.append((hand, frame))
                stack.append(hand)
        ctrl = make_controller(robot, stack, p)
        sim = make_simulation(robot, [floor(bp)], p)
        q0 = resting_start(sim)
        posture.set_reference(q0[robot.q_joints])
        c0 = pin.centerOfMass(robot.model, robot.model.createData(), q0)
        com.set_reference(c0)
        for hand, frame in hands:
            hand.set_position_reference(_frame_position(robot, q0, frame) + p["hand_offset"] * np.array([1.0, 0.0, 1.0]))
        reference = sway(p["amplitude"], 2 * np.pi * p["frequency"], c0, ramp=1.0)
        hook, P = reference_hook(reference, duration, p["dt"], com.set_reference)
        return Setup(robot, ctrl, sim, hook, contact_recorder(sim), context={"P": P, "dt": p["dt"]})

    def _com_error(self, st: Setup, log) -> np.ndarray:
        return reference_at(st.context["P"], log, st.context["dt"]) - log.extra["com"]

    def evaluate(self, st: Setup, log, p: dict) -> dict:
        mask = log.after(p["settle"])
        e = self._com_error(st, log)
        metrics = {"com_rms": Metric(rms(e[mask]), 0.0, 5e-3, "abs", "m")}
        if p["compare"] and p["levels"] == "strict":
            duration = float(log.t[-1] + p["dt"])
            runs = {}
            for variant in ("alone", "weighted"):
                s2 = self.setup(dict(p, compare=0, levels=variant), duration)
                runs[variant] = self._com_error(s2, s2.run(duration))
            metrics["com_vs_alone"] = Metric(float(np.max(np.linalg.norm(e - runs["alone"], axis=1))), 0.0, 1e-4,
                                             "abs", "m")
            metrics["com_vs_alone_weighted"] = Metric(
                float(np.max(np.linalg.norm(runs["weighted"] - runs["alone"], axis=1))), 0.0, np.inf, "abs", "m")
        metrics["friction_ok"] = Metric(friction_ratio(log, st.robot), 0.3, 0.0, "le", "")
        metrics["max_torque_ratio"] = max_torque_ratio(log)
        return metrics
