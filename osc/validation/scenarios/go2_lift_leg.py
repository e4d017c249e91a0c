"""``go2-lift-leg``: the Go2 stands on three feet, lifts the fourth 5 cm and puts it back down.

The stack is the go2 balance stack of ``go2-stand`` (:func:`.whole_body.balance_stack`, rigid
point contacts, CoM, posture, base orientation, force regularisation) on the same floor
(:func:`.stand.floor`: elliptic cones, ``impratio`` 10), from the same resting start, plus a
soft :class:`~tasks.PositionTask` on the lifted foot's frame (the centre of its sphere, weight
``w_foot``). The feet are rolling sphere contacts (:class:`~tasks.PointContact` with ``radius``):
the legs pivot about the spheres' lowest points as MuJoCo's spheres do (~0.15 rad as the legs bend
for the shift). An earlier model held a material point of each sphere fixed instead; it left the
legs with a ~0.2 N·m torque the model did not have and needed CoM / base gains of 50 1/s².
The solver is the walks' (:func:`.common.contact_switching_solver`: no false "primal infeasible" at the
touch-down, whose cold retry made the run depend on the machine's load).
Phases (``t_start`` then back to back; :func:`schedule`):

1. *shift*: the CoM reference moves (C² quintic smoothstep over ``t_shift``) horizontally
   towards the centroid of the three stance feet, to the first point of that segment that is
   ``com_margin`` inside every edge of the support triangle (:func:`com_target`); all four
   feet are in contact.
2. *unload*: the lifted foot's contact is :meth:`~tasks.PointContact.deactivate`\\ d over
   ``t_unload``: its normal-force bound falls linearly from the force of that tick to zero,
   then its rigid motion rows are released.
3. *swing*: the foot's position task, until now holding the stance position (consistent with
   the rigid contact), follows ``p_lift + height · b(s) e_z`` over ``t_swing`` with
   ``b(s) = 64 s³ (1 − s)³`` (:func:`lift_profile`: peak 1 at ``s = ½``, zero velocity *and*
   acceleration at lift-off and at touch-down, so the foot lands softly), starting ``t_release``
   after the end of the unload ramp. ``p_lift`` is the
   foot's position when its contact was released (the unloaded foot sits at the floor's
   surface, ~1 mm above its loaded stance position in MuJoCo's soft floor).
4. *load*: the contact is :meth:`~tasks.PointContact.activate`\\ d again over ``t_load`` (its
   rigid motion reference resets to the touch-down placement); the force bound rises from 0
   to ``weight / 2`` (not to ``f_max``, which would let the force jump by ``f_max Δt / t_load``
   per tick), then after ``t_pause`` the CoM goes back (quintic, ``t_shift``).

Metrics (MuJoCo's measurements, from the first tick at which the floor carries 95 % of the
weight, :func:`osc.validation.metrics.supported_from`, to the end): ``force_jump`` [N] — the largest
one-tick change of any foot's contact force vector (lift-off and touch-down included);
``lift_height`` [m] — the lifted foot's highest rise above its start (MuJoCo body of its contact
frame); ``no_fall`` [m] — the largest change of the base height; ``non_foot_contacts``
— ticks with a robot–floor contact that is not a foot; ``foot_slip`` [m] — horizontal
displacement of the stance feet; ``max_torque_ratio``; ``touchdown_error`` [m] — horizontal
distance between where the foot's centre landed (end of the swing) and where it lifted off.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

import robots
import tasks
from osc.validation.metrics import drift, foot_slip, max_torque_ratio, non_foot_contact_ticks, rise, supported_tick

from .base import NONNEGATIVE, POSITIVE, Metric, Param, Scenario, Setup, register
from .common import contact_switching_solver, make_controller, make_simulation
from .stand import balance_params, floor
from .whole_body import balance_stack, contact_recorder, floor_recorder, resting_start

__all__ = ["GO2_LEGS", "Go2LiftLeg", "com_target", "lift_profile", "schedule", "smoothstep5"]

GO2_LEGS = ("FL", "FR", "RL", "RR")  # robot.feet order of the go2


def smoothstep5(s: float, duration: float) -> tuple[float, float, float]:
    """Quintic smoothstep ``σ = 10s³ − 15s⁴ + 6s⁵`` of ``s ∈ [0, 1]`` (clipped) with ``dσ/dt``
    and ``d²σ/dt²`` for a transition lasting ``duration`` seconds: C², zero velocity and
    acceleration at both ends (the cubic ``3s² − 2s³`` would step the CoM acceleration
    feed-forward, i.e. the contact forces, at its ends)."""
    if s <= 0.0:
        return 0.0, 0.0, 0.0
    if s >= 1.0:
        return 1.0, 0.0, 0.0
    sig = s**3 * (10 - 15 * s + 6 * s * s)
    dsig = 30 * s * s * (1 - s) ** 2 / duration
    ddsig = 60 * s * (1 - s) * (1 - 2 * s) / duration**2
    return sig, dsig, ddsig


def lift_profile(s: float, duration: float) -> tuple[float, float, float]:
    """Swing height profile ``b(s) = 64 s³ (1 − s)³`` (``s ∈ [0, 1]``, zero outside) with its
    time derivatives for a swing lasting ``duration`` seconds: 0 → 1 (at ``s = ½``) → 0, with
    zero velocity and zero acceleration at lift-off and at touch-down."""
    if s <= 0.0 or s >= 1.0:
        return 0.0, 0.0, 0.0
    u = 1.0 - s
    b = 64 * s**3 * u**3
    db = 192 * s * s * u * u * (u - s) / duration
    ddb = 384 * s * u * (u * u - 3 * s * u + s * s) / duration**2
    return b, db, ddb


def _edge_distances(point: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Signed distances of a 2-D point to the edges of a convex polygon (positive inside)."""
    centre = poly.mean(axis=0)
    out = []
    for a, b in zip(poly, np.roll(poly, -1, axis=0)):
        n = np.array([b[1] - a[1], a[0] - b[0]])
        n /= np.linalg.norm(n)
        if n @ (centre - a) < 0:
            n = -n
        out.append(n @ (point - a))
    return np.array(out)


def com_target(c0: np.ndarray, stance_xy: np.ndarray, margin: float) -> np.ndarray:
    """Horizontal CoM target: the first point of the segment from ``c0`` (its xy) to the
    centroid of the stance feet ``stance_xy`` (k × 2) at least ``margin`` [m] inside every edge
    of their support polygon (the centroid if it has less margin). Keeps ``c0``'s height."""
    c0 = np.asarray(c0, dtype=float)
    poly = np.asarray(stance_xy, dtype=float)
    g = poly.mean(axis=0)
    d0, d1 = _edge_distances(c0[:2], poly), _edge_distances(g, poly)
    s = 0.0  # edge distances are affine in s along the segment: the feasible set is [s, 1]
    for a, b in zip(d0, d1):
        if a < margin:
            s = max(s, 1.0 if b <= a else (margin - a) / (b - a))
    s = min(s, 1.0)
    out = c0.copy()
    out[:2] = (1 - s) * c0[:2] + s * g
    return out


def schedule(p: dict) -> dict:
    """Phase start times [s]: shift, unload, swing, load, back (and ``end`` of the motion)."""
    t = {"shift": p["t_start"]}
    t["unload"] = t["shift"] + p["t_shift"]
    t["swing"] = t["unload"] + p["t_unload"] + p["t_release"]
    t["load"] = t["swing"] + p["t_swing"]
    t["back"] = t["load"] + p["t_load"] + p["t_pause"]
    t["end"] = t["back"] + p["t_shift"]
    return t


def _params() -> dict:
    p = balance_params(with_sway=False, f_min=1.0)
    p.update({
        "leg": Param("FL", "", "the leg that lifts its foot", GO2_LEGS),
        "height": Param(0.05, "m", "lift height of the foot", bounds=POSITIVE),
        "com_margin": Param(0.05, "m", "the shifted CoM is this far inside every edge of the stance triangle",
                            bounds=NONNEGATIVE),
        "foot_kp": Param(400.0, "1/s^2", "lifted foot position task stiffness", aliases=("kp_foot",), bounds=POSITIVE),
        "foot_weight": Param(1.0, "", "lifted foot position task weight", aliases=("w_foot",), bounds=POSITIVE),
        "t_start": Param(0.25, "s", "start of the CoM shift", bounds=NONNEGATIVE),
        "t_shift": Param(1.0, "s", "duration of each CoM shift (towards the stance feet and back)", bounds=POSITIVE),
        "t_unload": Param(0.3, "s", "contact deactivation ramp (normal force to zero)", bounds=POSITIVE),
        "t_release": Param(0.02, "s", "wait between the contact release and the lift", bounds=NONNEGATIVE),
        "t_swing": Param(1.0, "s", "duration of the swing (up and down)", bounds=POSITIVE),
        "t_load": Param(0.3, "s", "contact activation ramp after touch-down", bounds=POSITIVE),
        "t_pause": Param(0.1, "s", "wait between the end of the activation ramp and the CoM shift back",
                         bounds=NONNEGATIVE),
        "max_force_jump": Param(5.0, "N", "pass bound of force_jump", bounds=POSITIVE),
        "max_touchdown_error": Param(5e-3, "m", "pass bound of touchdown_error", bounds=POSITIVE),
        "max_height_change": Param(0.03, "m", "pass bound of no_fall (base height change)", bounds=POSITIVE),
    })
    return p


@register
class Go2LiftLeg(Scenario):
    name = "go2-lift-leg"
    description = "Unitree Go2 shifts its CoM over three feet, unloads the fourth, lifts it 5 cm and puts it back"
    default_duration = 4.0
    params = _params()

    def min_duration(self, p: dict) -> float:
        # the whole motion: shift, unload, swing, load and the CoM back (schedule()["end"])
        return schedule(p)["end"]

    def setup(self, p: dict, duration: float) -> Setup:
        robot = robots.load("go2")
        contacts, com, _, _, stack = balance_stack(robot, p)
        leg = GO2_LEGS.index(p["leg"])
        contact = contacts[leg]
        foot = tasks.PositionTask(contact.frame, kp=p["foot_kp"], weight=p["foot_weight"],
                                  name=f"swing:{contact.frame}")
        stack.append(foot)
        ctrl = make_controller(robot, stack, p, solver=contact_switching_solver(p))
        sim = make_simulation(robot, [floor(p)], p)
        q0 = resting_start(sim)

        m = robot.model
        d = m.createData()
        pin.framesForwardKinematics(m, d, q0)
        c0 = pin.centerOfMass(m, d, q0).copy()
        feet0 = np.array([d.oMf[robot.frame_id(f.frame)].translation for f in robot.feet])
        stance = [i for i in range(len(robot.feet)) if i != leg]
        c1 = com_target(c0, feet0[stance, :2], p["com_margin"])
        p_stance = feet0[leg].copy()
        foot.set_position_reference(p_stance)
        T = schedule(p)
        weight = robot.mass * 9.81
        state = {"unloaded": False, "lift": None, "loaded": False}
        ez = np.array([0.0, 0.0, 1.0])

        def hook(t, ctrl_):
            # CoM: c0 → c1 (shift), back to c0 after touch-down
            s1 = smoothstep5((t - T["shift"]) / p["t_shift"], p["t_shift"])
            s2 = smoothstep5((t - T["back"]) / p["t_shift"], p["t_shift"])
            sig, dsig, ddsig = s1[0] - s2[0], s1[1] - s2[1], s1[2] - s2[2]
            dc = c1 - c0
            com.set_reference(c0 + sig * dc, dsig * dc, ddsig * dc)
            # contact switching
            if not state["unloaded"] and t >= T["unload"] - 1e-9:
                contact.deactivate(t, p["t_unload"])
                state["unloaded"] = True
            if state["unloaded"] and state["lift"] is None and not contact.motion_active(t):
                # released: the swing starts where the (unloaded) foot is now
                state["lift"] = ctrl_.rd.frame_placement(contact.frame_id).translation.copy()
            if not state["loaded"] and t >= T["load"] - 1e-9:
                contact.activate(t, p["t_load"], force=0.5 * weight)
                state["loaded"] = True
            # foot: stance position, then the swing from the lift-off position
            if state["lift"] is None:
                foot.set_position_reference(p_stance)
            else:
                b, db, ddb = lift_profile((t - T["swing"]) / p["t_swing"], p["t_swing"])
                foot.set_position_reference(state["lift"] + p["height"] * b * ez, p["height"] * db * ez,
                                            p["height"] * ddb * ez)

        return Setup(robot, ctrl, sim, hook, contact_recorder(sim, floor_recorder(sim)),
                     context={"leg": leg, "stance": stance, "state": state, "T": T, "c1": c1, "c0": c0})

    def evaluate(self, st: Setup, log, p: dict) -> dict:
        ctx = st.context
        leg, stance, T = ctx["leg"], ctx["stance"], ctx["T"]
        F = log.extra["foot_force"]
        k0 = supported_tick(log, st.robot)
        n = len(log.t)
        empty = k0 >= n - 1
        jump = float(np.max(np.linalg.norm(np.diff(F[k0:], axis=0), axis=-1))) if not empty else float("inf")
        P = log.extra["feet_pos"]
        lift = rise(P[k0:, leg, 2])
        # lift-off: the last tick before the swing starts; landing: the end of the swing (after it
        # the loaded leg rolls on its sphere, which moves the sphere's centre legitimately)
        k_lift = min(int(np.searchsorted(log.t, T["swing"] - 1e-9)), n - 1)
        k_land = min(int(np.searchsorted(log.t, T["load"] - 1e-9)), n - 1)
        td = float(np.linalg.norm(P[k_land, leg, :2] - P[k_lift, leg, :2]))
        return {
            "force_jump": Metric(jump, p["max_force_jump"], 0.0, "le", "N"),
            "lift_height": Metric(lift, p["height"], 0.1 * p["height"], "abs", "m"),
            "no_fall": Metric(drift(log.extra["base_pos"][:, 2]), p["max_height_change"], 0.0, "le", "m"),
            "non_foot_contacts": Metric(non_foot_contact_ticks(log), 0.0, 0.0, "le", "ticks"),
            "foot_slip": Metric(foot_slip(log, st.robot, stance), 0.0, 1e-3, "abs", "m"),
            "max_torque_ratio": max_torque_ratio(log),
            "touchdown_error": Metric(td, p["max_touchdown_error"], 0.0, "le", "m"),
        }

