"""``g1-walk``, ``talos-walk``, ``go2-trot``: walking and trotting through the same whole-body QP, in MuJoCo.

The walking layer (:mod:`osc.walking`) plans the footsteps (straight, turning by ``turn`` over the walk,
sideways by ``lateral`` per step), the ZMP (under the stance feet, moved across in each double support),
the CoM of the linear inverted pendulum that realises it, the swing trajectories (zero velocity and
acceleration at lift-off and touch-down) and the contact switches (the contacts' force ramps); its
:class:`~osc.walking.Walker` hands them to the balance stack of the stands (:func:`.whole_body.balance_stack`:
rigid sole or point contacts, force regularisation, CoM, base orientation, posture, torque limits) plus
one ``FrameTask`` per sole (a ``PositionTask`` per point foot). The whole-body QP stays the controller. The
trot (``go2-trot``) swings the diagonal pairs together (:func:`~osc.walking.plan_trot`); its ZMP, on each
pair's support line in turn, stays where the diagonals cross.

Parameters: ``speed`` [m/s] and ``step_duration`` [s] set the advance of the feet's middle per step
(``speed · step_duration``; each foot moves twice that, once on the first and the last step),
``distance`` [m] the path's length, ``turn`` [rad] the heading's change over it, ``double_support`` the
share of a step with all feet down. The controller's support polygon is the sole rectangle shrunk by
``cop_margin`` (a CoP at the very edge rocks MuJoCo's sole). MuJoCo's floor is harder than the stands'
(``floor_solimp0`` 0.99): a touching foot carries its load within a fraction of a millimetre, as the
controller's rigid contact assumes (at 0.9 a landing foot needs ~2 mm of penetration before it carries
anything, and the force it was planned to take arrives late, at once).

Metrics (MuJoCo's measurements, from the first tick the floor carries 95 % of the weight):
``distance_walked`` [m] — the base's displacement along the planned chord (start to end of the feet's
middle), ≥ 0.95 × that chord; ``no_fall`` [m] — the largest drop of the base below its start height
(≤ 10 % of it) with ``non_foot_contacts`` = 0; ``foot_slip`` [m] — the largest slide of a foot within one
of its stances (between the end of the ramp after a touch-down and the start of the unloading before the
next lift-off) < 5 mm; ``force_jump`` [N] — the largest one-tick change of any foot's contact force vector,
every lift-off and touch-down included, < 10 % of the weight; ``com_rms`` [m] — MuJoCo's CoM against the
pendulum's plan (horizontal), reported, < 2 cm; ``friction_ok`` — the largest ``‖f_t‖/f_n`` of a foot's
total contact force (MuJoCo's, summed over the foot's contact points: what the controller's friction cone
bounds, and what makes a rigid sole slide) while the foot carries at least 10 % of the weight, ≤ the
controller's μ. In the first ~25 ms of a landing, MuJoCo's soft contact builds the normal force a few ms
behind the planned one while the tangential force follows the plan, so a foot carrying 2–6 % of the
weight shows ratios up to ~0.5 for a few ticks: ``landing_friction``, the same ratio from 2 % of the weight
on, is held to the simulated floor's own coefficient (``floor_friction``); ``max_torque_ratio`` ≤ 1;
``fallback_ticks`` = 0 (every tick solved by the QP itself).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pinocchio as pin

import robots
import tasks
from osc.validation.metrics import fallback_ticks, max_torque_ratio, non_foot_contact_ticks, rms, supported_tick
from osc.walking import Walker, WalkingPattern, plan_trot, plan_walk

from .base import ANY, POSITIVE, Bounds, Metric, Param, Scenario, Setup, register
from .common import contact_switching_solver, make_controller, make_simulation
from .stand import balance_params, floor
from .whole_body import balance_stack, contact_recorder, floor_recorder, resting_start

__all__ = ["G1Walk", "Go2Trot", "TalosWalk", "foot_placements", "walk_metrics"]


def foot_placements(robot, q: np.ndarray) -> list[tuple[float, float, float, float]]:
    """Each foot's placement ``(x, y, z, yaw)`` at ``q`` with ``z`` the frame's height when the foot just
    touches flat ground at z = 0 (0 for a sole frame, the radius for a sphere foot's centre)."""
    d = robot.model.createData()
    pin.framesForwardKinematics(robot.model, d, q)
    out = []
    for f in robot.feet:
        M = d.oMf[robot.frame_id(f.frame)]
        z = f.radius if f.kind == "point" else 0.0
        out.append((float(M.translation[0]), float(M.translation[1]), z, math.atan2(M.rotation[1, 0], M.rotation[0, 0])))
    return out


def _params(robot: str, **defaults) -> dict:
    p = balance_params(with_sway=False, floor_solimp0=0.99, com_kp=40.0, base_kp=40.0,
                       **{k: v for k, v in defaults.items() if k in ("f_min", "mu")})
    p.update({
        "speed": Param(defaults.get("speed", 0.15), "m/s", "walking speed (the feet's middle)", bounds=POSITIVE),
        "distance": Param(defaults.get("distance", 1.0), "m", "length of the path", bounds=POSITIVE),
        "turn": Param(0.0, "rad", "change of heading over the walk (positive: to the left)", bounds=ANY),
        "lateral": Param(0.0, "m", "sideways displacement per step (positive: to the left)", bounds=ANY),
        "step_duration": Param(defaults.get("step_duration", 0.9), "s", "one step: swing plus double support",
                               bounds=POSITIVE),
        "double_support": Param(defaults.get("double_support", 0.3), "", "share of a step with every foot down",
                                bounds=Bounds(0.0, 1.0, low_open=True, high_open=True)),
        "step_height": Param(defaults.get("step_height", 0.05), "m", "swing apex above the ground", bounds=POSITIVE),
        "foot_kp": Param(400.0, "1/s^2", "foot task stiffness", bounds=POSITIVE),
        "foot_weight": Param(10.0, "", "foot task weight in swing", bounds=POSITIVE),
        "cop_margin": Param(defaults.get("cop_margin", 0.8), "", "share of the sole rectangle the controller's CoP "
                            "bounds use", bounds=Bounds(0.0, 1.0, low_open=True)),
        "zmp_inset": Param(defaults.get("zmp_inset", 0.0), "m", "the planned ZMP sits this far inside each sole's "
                           "centre, towards the feet's middle", bounds=ANY),
        "zmp_x": Param(defaults.get("zmp_x", 0.0), "m", "the planned ZMP sits this far ahead of each sole frame",
                       bounds=ANY),
        "t_start": Param(1.0, "s", "standing time before the first step", bounds=POSITIVE),
        "max_slip": Param(5e-3, "m", "pass bound of foot_slip (per stance)", bounds=POSITIVE),
        "max_jump": Param(0.1, "", "pass bound of force_jump, as a share of the weight", bounds=POSITIVE),
        "max_com_rms": Param(0.02, "m", "pass bound of com_rms", bounds=POSITIVE),
    })
    p.pop("settle", None)
    return p


class _Walk(Scenario):
    robot_name = ""
    gait = "walk"  # (or "trot": plan_trot's diagonal pairs)
    camera = (120.0, -10.0, 2.5)  # from the front-left, the whole walk in view (the camera follows the base)

    @property
    def default_duration(self) -> float:
        """The walk's own length with the default parameters: its last touch-down, the ramp after it, 1 s."""
        return self.min_duration(self.resolve())

    def _steps(self, p: dict, feet0: list) -> list:
        """The footstep plan of the parameters ``p`` from the feet placements ``feet0``."""
        T = p["step_duration"]
        t_double = p["double_support"] * T
        plan = plan_walk if self.gait == "walk" else plan_trot
        return plan(feet0, distance=p["distance"], step_length=p["speed"] * T, turn=p["turn"], lateral=p["lateral"],
                    t_start=p["t_start"], t_single=T - t_double, t_double=t_double)

    def min_duration(self, p: dict) -> float:
        robot = robots.load(self.robot_name)
        steps = self._steps(p, foot_placements(robot, robot.q_home))
        return steps[-1].t_land + p["double_support"] * p["step_duration"] + 1.0

    def check_duration(self, params: dict, duration: float | None = None, label: str = "duration") -> float:
        return super().check_duration(params, self.min_duration(params) if duration is None else duration, label)

    def __call__(self, overrides: dict | None = None, duration: float | None = None, progress: bool = False):
        params = self.resolve(overrides)
        return self.run(params, self.check_duration(params, duration), progress)

    def setup(self, p: dict, duration: float) -> Setup:
        robot = robots.load(self.robot_name)
        robot.feet = [dataclasses.replace(f, half_length=f.half_length * p["cop_margin"],
                                          half_width=f.half_width * p["cop_margin"]) for f in robot.feet]
        contacts, com, _, forces, stack = balance_stack(robot, p)
        # a sole's pose, a point foot's position (its frame turns with the shank)
        feet = [(tasks.FrameTask if f.kind != "point" else tasks.PositionTask)(f.frame, kp=p["foot_kp"], weight=1e-3,
                                                                              name=f"foot:{f.frame}")
                for f in robot.feet]
        stack += feet
        base = next(t for t in stack if t.name == "base_orientation")
        ctrl = make_controller(robot, stack, p, solver=contact_switching_solver(p))
        sim = make_simulation(robot, [floor(p)], p)
        q0 = resting_start(sim)
        feet0 = foot_placements(robot, q0)
        steps = self._steps(p, feet0)
        t_double = p["double_support"] * p["step_duration"]
        c0 = pin.centerOfMass(robot.model, robot.model.createData(), q0).copy()
        middle = np.mean([f[:2] for f in feet0], axis=0)
        # each sole's ZMP point ``zmp_x`` ahead and ``zmp_inset`` towards the feet's middle (along its own y axis)
        offsets = [(p["zmp_x"], -float(np.sign(-math.sin(f[3]) * (f[0] - middle[0])
                                              + math.cos(f[3]) * (f[1] - middle[1]))) * p["zmp_inset"]) for f in feet0]
        pattern = WalkingPattern(feet0, steps, c0, dt=p["dt"], height=p["step_height"], t_double=t_double,
                                 zmp_offsets=offsets)
        weight = robot.mass * 9.81
        walker = Walker(pattern, com, feet, contacts, weight, base=base, swing_weight=p["foot_weight"], forces=forces)
        record = contact_recorder(sim, floor_recorder(sim))
        return Setup(robot, ctrl, sim, walker, record, context={"pattern": pattern, "weight": weight})

    def evaluate(self, st: Setup, log, p: dict) -> dict:
        return walk_metrics(st, log, p)


def _foot_friction(F: np.ndarray, min_force: float) -> float:
    """The largest ``‖f_t‖/f_n`` of a foot's total contact force ``F`` (ticks × feet × 3, world) while its
    normal force is at least ``min_force`` [N]."""
    fn = F[..., 2]
    loaded = fn >= min_force
    if not np.any(loaded):
        return 0.0
    return float(np.max(np.hypot(F[..., 0], F[..., 1])[loaded] / fn[loaded]))


def walk_metrics(st: Setup, log, p: dict) -> dict:
    """The walking metrics of the module docstring from a closed-loop log."""
    pattern, weight = st.context["pattern"], st.context["weight"]
    k0 = supported_tick(log, st.robot)
    n = len(log.t)
    F = log.extra["foot_force"]
    jump = float(np.max(np.linalg.norm(np.diff(F[k0:], axis=0), axis=-1))) if k0 < n - 1 else float("inf")
    base = log.extra["base_pos"]
    start = np.mean([f[:2] for f in pattern.feet0], axis=0)
    end = np.mean([f[:2] for f in pattern.final_placements], axis=0)
    chord = end - start
    u = chord / max(np.linalg.norm(chord), 1e-12)
    walked = float((base[-1, :2] - base[k0, :2]) @ u)
    drop = float(base[k0, 2] - np.min(base[k0:, 2]))
    slide = log.extra["feet_slide"]
    slip = 0.0
    for i in range(len(st.robot.feet)):
        for a, b in pattern.stance_windows(i):
            ka, kb = int(np.searchsorted(log.t, a)), min(int(np.searchsorted(log.t, b)), n - 1)
            ka = max(ka, k0)
            if kb > ka:
                slip = max(slip, float(np.max(np.linalg.norm(slide[ka:kb + 1, i, :2] - slide[ka, i, :2], axis=1))))
    plan = np.array([pattern.com(t)[0][:2] for t in log.t])
    com_err = log.extra["com"][k0:, :2] - plan[k0:]
    return {
        "distance_walked": Metric(walked, 0.95 * float(np.linalg.norm(chord)), 0.0, "ge", "m"),
        "no_fall": Metric(drop, 0.1 * float(base[k0, 2]), 0.0, "le", "m"),
        "non_foot_contacts": Metric(non_foot_contact_ticks(log), 0.0, 0.0, "le", "ticks"),
        "foot_slip": Metric(slip, p["max_slip"], 0.0, "le", "m"),
        "force_jump": Metric(jump, p["max_jump"] * weight, 0.0, "le", "N"),
        "com_rms": Metric(rms(com_err), p["max_com_rms"], 0.0, "le", "m"),
        "friction_ok": Metric(_foot_friction(F[k0:], 0.1 * weight), p["mu"], 0.0, "le", ""),
        "landing_friction": Metric(_foot_friction(F[k0:], 0.02 * weight), p["floor_friction"], 0.0, "le", ""),
        "max_torque_ratio": max_torque_ratio(log),
        "fallback_ticks": Metric(fallback_ticks(log), 0.0, 0.0, "le", "ticks"),
    }


@register
class G1Walk(_Walk):
    name = "g1-walk"
    description = "Unitree G1 walks 1 m at 0.15 m/s (footsteps, LIPM/DCM CoM, swing feet) through the same QP"
    robot_name = "g1"
    params = _params("g1")


@register
class TalosWalk(_Walk):
    name = "talos-walk"
    description = "Talos walks 1 m at 0.15 m/s through the same QP (the peers' robot)"
    robot_name = "talos"
    params = _params("talos", step_duration=0.8, step_height=0.05)


@register
class Go2Trot(_Walk):
    name = "go2-trot"
    description = "Unitree Go2 trots 1 m at 0.2 m/s (diagonal pairs, LIPM CoM, swing feet) through the same QP"
    robot_name = "go2"
    gait = "trot"
    camera = (130.0, -15.0, 1.5)
    params = _params("go2", f_min=1.0, speed=0.2, step_duration=0.4, double_support=0.25, step_height=0.05)
