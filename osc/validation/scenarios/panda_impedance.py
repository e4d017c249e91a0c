"""``panda-impedance``: the Panda's tool behaves as the chosen mass–spring–damper.

:class:`~tasks.ImpedanceTask` on the tool position (``stiffness`` K_P, ``damping_ratio`` ζ),
orientation held, posture in the redundancy. A known force ``F`` is applied to the tool in
MuJoCo (``xfrc_applied``, unknown to the controller unless it senses it) along x, then y,
then z, each for ``hold`` seconds with a pause between; each push rises and falls linearly over
``rise`` (20 ms: a step would ask the shaped inertia for a torque step, which the Panda's
1000 N·m/s rate limit refuses), and the damping fit starts once it is constant.

* ``inertia_shaping=0`` (default): no force sensing; the closed loop is
  ``Λ(q) ë + K_D ė + K_P e = F`` with ``K_D`` designed from Λ so that every mode has ζ.
* ``inertia_shaping=1``: the wrist F/T reading is fed back and the closed loop is
  ``M_d ë + K_D ė + K_P e = F`` with ``K_D = 2ζ√(K_P M_d)``; then ``ω_n = √(K_P/M_d)``.

Metrics, per axis: ``stiffness_<axis>`` = F / steady displacement (within 2 % of K_P) and
``zeta_<axis>`` from a second-order fit of the step response (within 10 % of ζ); with shaping
also ``omega_n_<axis>`` within 5 % of √(K_P/M_d). Without shaping the closed loop has three
modes (the eigenvectors ``v_i`` of Λ, each ``λ_i η̈ + 2ζ√(K_P λ_i) η̇ + K_P η = v_iᵀ F`` in
``η_i = v_iᵀ e``): the fit is made on the modal coordinate that the push excites most,
with Λ computed by pinocchio at the pushed equilibrium.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

import robots
import tasks

from .base import ANY, NONNEGATIVE, POSITIVE, Bounds, Metric, Param, Scenario, Setup, register
from .common import DT, make_controller, make_simulation, tool_down_start, tool_recorder
from .slider_force import second_order_fit

AXES = "xyz"


@register
class PandaImpedance(Scenario):
    name = "panda-impedance"
    description = "Panda tool impedance: stiffness, damping ratio (and natural frequency with inertia shaping) under known pushes"
    default_duration = 6.5
    params = {
        "stiffness": Param(500.0, "N/m", "K_P (isotropic)", bounds=POSITIVE),
        "damping_ratio": Param(0.7, "", "damping ratio ζ", aliases=("zeta",), bounds=POSITIVE),
        "inertia_shaping": Param(False, "", "feed the F/T wrench back and impose M_d"),
        "inertia": Param(2.0, "kg", "M_d with inertia shaping", bounds=POSITIVE),
        "force": Param(10.0, "N", "push applied to the tool along each axis", bounds=POSITIVE),
        "hold": Param(1.5, "s", "duration of each push (its last 0.3 s give the steady displacement)",
                      bounds=Bounds.above(0.3)),
        "pause": Param(0.5, "s", "pause before each push", bounds=NONNEGATIVE),
        "rise": Param(0.02, "s", "each push rises (and falls) linearly over this time: a step would ask the "
                      "shaped inertia for a torque step, beyond the Panda's 1000 N·m/s", bounds=NONNEGATIVE),
        "fit_window": Param(0.8, "s", "step-response window for the damping fit", bounds=Bounds.at_least(0.05)),
        "x": Param(0.5, "m", "tool position x", bounds=ANY),
        "y": Param(0.0, "m", "tool position y", bounds=ANY),
        "z": Param(0.4, "m", "tool position z", bounds=ANY),
        "dt": DT,
    }

    def min_duration(self, p: dict) -> float:
        # the z push (the third) must end, with its damping-fit window, inside the run
        return 2 * (p["pause"] + p["hold"]) + p["pause"] + max(p["hold"], p["fit_window"])

    def setup(self, p: dict, duration: float) -> Setup:
        robot = robots.load("panda")
        pose, q0 = tool_down_start(robot, p["x"], p["y"], p["z"])
        imp = tasks.ImpedanceTask(robot.tool_frame, p["stiffness"], damping_ratio=p["damping_ratio"],
                                  inertia=p["inertia"] if p["inertia_shaping"] else None, name="impedance")
        imp.set_reference(pose.translation)
        rot = tasks.OrientationTask(robot.tool_frame, kp=400.0, name="orientation")
        rot.set_reference(pose)
        ctrl = make_controller(robot, [imp, rot, tasks.PostureTask(kp=10.0, weight=1e-4, reference=q0),
                                       tasks.TorqueLimit()], p)
        sim = make_simulation(robot, [], p, q0=q0)
        body = sim.data.body(robot.tool_frame).id
        period = p["pause"] + p["hold"]

        rise = p["rise"]
        if rise > p["pause"]:
            raise ValueError(f"parameter 'rise' ({rise} s) must not exceed 'pause' ({p['pause']} s): each push "
                             "falls during the pause after it")

        def push(t):
            """(axis, fraction of the force) at t: each push ramps up over `rise` from its start, holds for
            `hold`, then ramps down over `rise` (in the next pause)."""
            for k in range(3):
                s = t - (k * period + p["pause"])
                if 0.0 <= s < p["hold"] + rise:
                    return k, 1.0 if rise <= 0.0 else min(1.0, s / rise, (p["hold"] + rise - s) / rise)
            return -1, 0.0

        def hook(t, _ctrl):
            k, frac = push(t)
            sim.data.xfrc_applied[body, :3] = 0.0
            if k >= 0:
                sim.data.xfrc_applied[body, k] = frac * p["force"]

        return Setup(robot, ctrl, sim, hook, tool_recorder(robot.tool_frame),
                     context={"x0": pose.translation.copy(), "period": period})

    def evaluate(self, st: Setup, log, p: dict) -> dict:
        out = {}
        pos = log.extra["tool_pos"] - st.context["x0"]
        K, zeta = p["stiffness"], p["damping_ratio"]
        for k, axis in enumerate(AXES):
            t_on = k * st.context["period"] + p["pause"]
            t_off = t_on + p["hold"]
            ss = (log.t >= t_off - 0.3) & (log.t < t_off)
            disp_vec = np.mean(pos[ss], axis=0)
            disp = float(disp_vec[k])
            out[f"stiffness_{axis}"] = Metric(p["force"] / disp if disp else float("nan"), K, 0.02, "rel", "N/m")
            # the free response once the push is constant (the fit is of a free response from any state)
            win = (log.t > t_on + p["rise"] + 2 * p["dt"]) & (log.t <= t_on + p["fit_window"])
            if p["inertia_shaping"]:
                signal = pos[win, k] - disp
            else:  # the modal coordinate of Λ this push excites most
                V = self._modes(st.robot, np.mean(log.q[ss], axis=0))
                vi = V[:, int(np.argmax(np.abs(V[k])))]
                signal = (pos[win] - disp_vec) @ vi
            wn, z = second_order_fit(signal, p["dt"])
            out[f"zeta_{axis}"] = Metric(z, zeta, 0.10, "rel", "")
            if p["inertia_shaping"]:
                out[f"omega_n_{axis}"] = Metric(wn, math.sqrt(K / p["inertia"]), 0.05, "rel", "rad/s")
        return out

    @staticmethod
    def _modes(robot, q) -> np.ndarray:
        """Eigenvectors of the tool's translational task-space inertia Λ = (J M⁻¹ Jᵀ)⁻¹ at q."""
        model, data = robot.model, robot.model.createData()
        pin.computeAllTerms(model, data, q, np.zeros(robot.nv))
        J = pin.getFrameJacobian(model, data, robot.frame_id(robot.tool_frame), pin.LOCAL_WORLD_ALIGNED)[:3]
        Linv = J @ np.linalg.solve(data.M, J.T)
        return np.linalg.eigh(Linv)[1]
