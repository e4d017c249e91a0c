"""The peers' benchmark scenarios S1 and S2 (``../shared/peers/common.py``) as MuJoCo scenarios.

Same robot (Panda, fingers welded), start posture ``q0`` (the Panda's ``q_home``, the peers'
``PANDA_Q0``), gains, weights and references as the TSID and PlaCo benchmark scripts, so
that ``osc bench s1`` / ``osc bench s2`` are comparable number for number with them; the
state of every tick comes from MuJoCo (the peers integrate ``pin.aba`` for S1 and the QP's
own acceleration for S2).

``s1`` — free motion
    :class:`~tasks.FrameTask` (6-D pose) on ``panda_hand_tcp``, ``K_P = 100``, ``K_D = 20``,
    weight 1, reference = the tool placement at ``q0`` moving on a circle of radius 5 cm in
    the world y–z plane at 0.5 Hz (through the start point at ``t = 0``, velocity and
    acceleration fed forward); :class:`~tasks.PostureTask` (``K_P = 10``, ``K_D = 2√10``,
    weight 1e-3, reference ``q0``); :class:`~tasks.TorqueLimit` (URDF effort limits).
    QP: 7 variables, 7 two-sided inequalities (TSID: 7 variables, 7 inequalities).
    Metrics (MuJoCo's tool body): [pos_err_at_2s], [rot_err_at_2s] at ``t = 2 s`` (what the
    peers report), [pos_err_rms_1to2s], [max_torque_ratio].

``s2`` — rigid point contact with a force reference
    The peers' model: a rigid :class:`~tasks.PointContact` at the tool (3-D force λ, normal
    +z, μ = 0.5, ``0 ≤ f_n ≤ 200`` N, contact acceleration constraint ``K_P = 100``,
    ``K_D = 20`` towards the start placement, hard), a force reference
    ``λ_ref = [0, 0, 10 + 5 sin 2πt]`` N (:class:`~tasks.ContactForceTask`, weight 1e-3 on all
    three components, as TSID's ``setRegularizationTaskWeightVector(ones)``), an
    :class:`~tasks.OrientationTask` (``K_P = 100``, ``K_D = 20``, weight 1), a posture task
    whose joint-3 reference swings ±0.3 rad at 0.5 Hz (with velocity and acceleration) so the
    arm moves in the null space of the contact and the orientation, and the torque limits.
    QP: 10 variables (q̈, λ), 3 equalities, 13 inequalities (TSID: 10, 3, 12).
    The physical scene: a stiff table (``k_e`` = 1e5 N/m, μ = 0.5) whose surface is at the
    tool's start height, so that the environment really pushes back with the force the
    controller asks for. Metrics: [force_rms_err] and [force_err_at_2s] of MuJoCo's measured
    normal force against ``λ_ref`` (of the tick that produced the torque), [pos_err_at_2s]
    (tool drift from its start point, includes the table's ``f/k_e`` compliance),
    [rot_err_at_2s], [contact_lost_ticks], [max_torque_ratio].
"""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np
import pinocchio as pin

import robots
import tasks
from osc.validation.metrics import contact_lost_ticks, max_torque_ratio, reference_at, rms, tick_at

from .base import MIN_WINDOW_TICKS, NONNEGATIVE, POSITIVE, Metric, Param, Scenario, Setup, register
from .common import make_controller, make_simulation, orientation_errors, reference_hook, run_params, tool_recorder
from .panda_reach import circle_reference

__all__ = ["PeerS1", "PeerS2", "s2_force_reference", "s2_posture_reference"]

T_TRACK = 2.0  # [s] the peers report the tracking error of the state at t = 2 s


def _common_params() -> dict:
    return {
        "kp": Param(100.0, "1/s^2", "end-effector (S1 pose / S2 orientation) stiffness", bounds=POSITIVE),
        "kd": Param(20.0, "1/s", "end-effector damping", bounds=NONNEGATIVE),
        "weight": Param(1.0, "", "end-effector task weight", bounds=POSITIVE),
        "posture_kp": Param(10.0, "1/s^2", "posture stiffness (damping 2 sqrt(kp))", bounds=POSITIVE),
        "posture_weight": Param(1e-3, "", "posture task weight", bounds=POSITIVE),
        **run_params(),
        "max_rot_err": Param(5e-3, "rad", "pass threshold on the orientation error at t = 2 s", bounds=POSITIVE),
    }


def _panda_at_home():
    """The Panda, the peers' start posture ``q0`` (its ``q_home``) and the tool placement there."""
    robot = robots.load("panda")
    q0 = robot.q_home.copy()
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q0)
    return robot, q0, data.oMf[robot.frame_id(robot.tool_frame)].copy()


def _rotation_error(log, R0: np.ndarray) -> np.ndarray:
    """Angle [rad] between the tool's logged rotation (MuJoCo) and ``R0`` at each tick."""
    return np.linalg.norm(orientation_errors(log.extra["tool_rot"], R0), axis=1)


@register
class PeerS1(Scenario):
    name = "s1"
    description = "peers' S1: Panda pose task on a 5 cm circle (0.5 Hz) + posture + torque limits"
    default_duration = 2.1
    params: ClassVar[dict] = {
        **_common_params(),
        "radius": Param(0.05, "m", "circle radius (y-z plane)", bounds=POSITIVE),
        "frequency": Param(0.5, "Hz", "revolutions per second", bounds=NONNEGATIVE),
        "max_pos_err": Param(1e-3, "m", "pass threshold on the position error at t = 2 s", bounds=POSITIVE),
    }

    def min_duration(self, p: dict) -> float:
        # the errors at t = T_TRACK (and over 1 s–T_TRACK) are what the peers report
        return T_TRACK + p["dt"]

    def setup(self, p: dict, duration: float) -> Setup:
        robot, q0, start = _panda_at_home()
        frame = robot.tool_frame
        ee = tasks.FrameTask(frame, kp=p["kp"], kd=p["kd"], weight=p["weight"], name="ee")
        posture = tasks.PostureTask(kp=p["posture_kp"], weight=p["posture_weight"], reference=q0)
        ctrl = make_controller(robot, [ee, posture, tasks.TorqueLimit()], p, rate_limit=False)
        ee.set_reference(start)
        p0 = start.translation.copy()
        r, w = p["radius"], 2.0 * math.pi * p["frequency"]
        hook, P = reference_hook(lambda t: circle_reference(t, p0, r, w), duration, p["dt"],
                                 ee.set_position_reference)
        sim = make_simulation(robot, [robots.Ground()], p, q0=q0)
        return Setup(robot, ctrl, sim, hook, tool_recorder(frame),
                     context={"P": P, "R0": start.rotation.copy(), "dt": p["dt"]})

    def evaluate(self, st: Setup, log, p: dict) -> dict:
        dt = st.context["dt"]
        err = np.linalg.norm(reference_at(st.context["P"], log, dt) - log.extra["tool_pos"], axis=1)
        rot = _rotation_error(log, st.context["R0"])
        i2 = tick_at(log, T_TRACK, dt)
        window = log.between(1.0, T_TRACK)
        return {
            "pos_err_at_2s": Metric(float(err[i2]), 0.0, p["max_pos_err"], "abs", "m"),
            "rot_err_at_2s": Metric(float(rot[i2]), 0.0, p["max_rot_err"], "abs", "rad"),
            "pos_err_rms_1to2s": Metric(rms(err[window]), 0.0, p["max_pos_err"], "abs", "m"),
            "max_torque_ratio": max_torque_ratio(log),
        }


def s2_force_reference(t: float) -> np.ndarray:
    """Peers' S2 force reference: the surface pushes up on the tool with 10 ± 5 N at 1 Hz [N]."""
    return np.array([0.0, 0.0, 10.0 + 5.0 * math.sin(2.0 * math.pi * t)])


def s2_posture_reference(t: float, q0: np.ndarray, amplitude: float = 0.3, frequency: float = 0.5):
    """Peers' S2 posture reference: ``q0`` with joint 3 (index 2) swinging; ``(q, v, a)``."""
    w = 2.0 * math.pi * frequency
    q, v, a = q0.copy(), np.zeros_like(q0), np.zeros_like(q0)
    q[2] += amplitude * math.sin(w * t)
    v[2] = amplitude * w * math.cos(w * t)
    a[2] = -amplitude * w * w * math.sin(w * t)
    return q, v, a


@register
class PeerS2(Scenario):
    name = "s2"
    description = "peers' S2: Panda rigid tool contact on a table, force ref 10+5 sin(2πt) N, swinging posture"
    default_duration = 2.1
    params: ClassVar[dict] = {
        **_common_params(),
        "mu": Param(0.5, "", "friction coefficient of the contact model and of the table", bounds=POSITIVE),
        "f_max": Param(200.0, "N", "normal force upper bound", bounds=POSITIVE),
        "contact_kp": Param(100.0, "1/s^2", "rigid-contact stabilisation stiffness (damping 2 sqrt(kp))",
                            bounds=NONNEGATIVE),
        "force_weight": Param(1e-3, "", "force reference weight", bounds=POSITIVE),
        "posture_amplitude": Param(0.3, "rad", "joint-3 posture swing amplitude", bounds=NONNEGATIVE),
        "posture_frequency": Param(0.5, "Hz", "joint-3 posture swing frequency", bounds=NONNEGATIVE),
        "k_e": Param(1e5, "N/m", "table stiffness", bounds=POSITIVE),
        "table_damping": Param(0.0, "N s/m", "table damping", bounds=NONNEGATIVE),
        "settle": Param(0.2, "s", "force metrics start here", bounds=NONNEGATIVE),
        "max_force_err": Param(0.5, "N", "pass threshold on the force errors", bounds=POSITIVE),
        "max_pos_err": Param(1e-3, "m", "pass threshold on the tool drift at t = 2 s", bounds=POSITIVE),
    }

    def min_duration(self, p: dict) -> float:
        # the errors at t = T_TRACK, and the force metrics from settle
        return max(T_TRACK + p["dt"], p["settle"] + MIN_WINDOW_TICKS * p["dt"])

    def setup(self, p: dict, duration: float) -> Setup:
        robot, q0, start = _panda_at_home()
        frame = robot.tool_frame
        kc = p["contact_kp"]
        contact = tasks.PointContact(frame, normal=(0.0, 0.0, 1.0), mu=p["mu"], f_min=0.0, f_max=p["f_max"],
                                     rigid=True, kp=kc, kd=2.0 * math.sqrt(kc), name="ee_contact")
        force = tasks.ContactForceTask(contact, reference=s2_force_reference(0.0), weight=p["force_weight"],
                                       name="force_ref")
        ori = tasks.OrientationTask(frame, kp=p["kp"], kd=p["kd"], weight=p["weight"], name="ee_ori")
        posture = tasks.PostureTask(kp=p["posture_kp"], weight=p["posture_weight"], reference=q0)
        ctrl = make_controller(robot, [contact, force, ori, posture, tasks.TorqueLimit()], p, rate_limit=False)
        ori.set_reference(start)
        dt = p["dt"]
        n = round(duration / dt) + 1
        amp, freq = p["posture_amplitude"], p["posture_frequency"]
        F = [s2_force_reference(k * dt) for k in range(n)]
        Q = [s2_posture_reference(k * dt, q0, amp, freq) for k in range(n)]
        last = n - 1
        set_force, set_posture = force.set_reference, posture.set_reference

        def hook(t, _ctrl):
            k = min(int(t / dt + 0.5), last)
            set_force(F[k])
            set_posture(*Q[k])

        # the table surface at the tool's start height: contact exactly at t = 0, no force yet
        table = robots.table(start.translation[2], center=(start.translation[0], start.translation[1]),
                             stiffness=p["k_e"], damping=p["table_damping"], friction=p["mu"], size=(0.15, 0.15))
        sim = make_simulation(robot, [table], p, q0=q0)
        return Setup(robot, ctrl, sim, hook, tool_recorder(frame),
                     context={"p0": start.translation.copy(), "R0": start.rotation.copy(), "dt": dt,
                              "F": np.array(F)})

    def evaluate(self, st: Setup, log, p: dict) -> dict:
        dt = st.context["dt"]
        f = log.surface_force[:, 0]
        # the force measured at tick k results from the torque of tick k − 1
        f_err = f - reference_at(st.context["F"], log, dt, lag=1)[:, 2]
        mask = log.after(p["settle"])
        i2 = tick_at(log, T_TRACK, dt)
        drift = np.linalg.norm(log.extra["tool_pos"] - st.context["p0"], axis=1)
        rot = _rotation_error(log, st.context["R0"])
        return {
            "force_rms_err": Metric(rms(f_err[mask]), 0.0, p["max_force_err"], "abs", "N"),
            "force_err_at_2s": Metric(float(abs(f_err[i2])), 0.0, p["max_force_err"], "abs", "N"),
            "pos_err_at_2s": Metric(float(drift[i2]), 0.0, p["max_pos_err"], "abs", "m"),
            "rot_err_at_2s": Metric(float(rot[i2]), 0.0, p["max_rot_err"], "abs", "rad"),
            "contact_lost_ticks": Metric(contact_lost_ticks(f, mask), 0.0, 0.0, "abs", "ticks"),
            "max_torque_ratio": max_torque_ratio(log),
        }
