"""``slider-force``: force control of a mass on an environment spring through the environment model f = k_e x.

A slider of mass ``m`` touches a wall of stiffness ``k_e`` (``f_e = k_e x``) and must press
with ``f_d``; an unknown constant disturbance ``f_dist`` also resists its motion (applied in
MuJoCo as a joint force ``−f_dist``, never told to the controller). The
:class:`~tasks.ForceTask` runs law ``fe`` or ``fd`` (``ḟ_e = k_e ẋ``, the variant without force
derivatives, unless ``derivative=force``), with the force-error gains k_pf, k_vf (the
parameters ``kpf``, ``kvf``: ``ForceTask.kpf``, ``ForceTask.kvf``).

Predictions (the closed forms of the two laws):

* law ``fe``: ``ë_f + k_vf ė_f + k_pf e_f = (k_e/m) f_dist`` → ``e_ss = k_e f_dist / (k_pf m)``,
  ``ω_n = √k_pf``, ``ζ = k_vf / (2 ω_n)``;
* law ``fd``: ``ë_f + k_vf ė_f + (k_pf + k_e/m) e_f = (k_e/m) f_dist`` → ``e_ss = f_dist /
  (k_pf m / k_e + 1)``, ``ω_n = √(k_pf + k_e/m)``, ``ζ = k_vf / (2 ω_n)``.

Metrics: ``e_ss`` = f_d − f (MuJoCo contact force, mean of the last 0.5 s) within 2 % of its
prediction; ``omega_n`` and ``zeta`` from the force step response (a second-order model
identified on the sampled error, see :func:`second_order_fit`) within 5 %.
"""

from __future__ import annotations

import math

import numpy as np

import robots
import tasks

from .base import ANY, NONNEGATIVE, POSITIVE, Bounds, Metric, Param, Scenario, Setup, register
from .common import AVERAGE, DT, make_controller, make_simulation


def second_order_fit(y: np.ndarray, dt: float) -> tuple[float, float]:
    """Natural frequency [rad/s] and damping ratio of a sampled free second-order response.

    Fits ``y_{k+1} = a₁ y_k + a₂ y_{k−1} + c`` by least squares; the roots ``z`` of
    ``z² − a₁ z − a₂`` are the discrete poles, ``s = ln z / Δt`` the continuous ones.
    """
    y = np.asarray(y, dtype=float)
    X = np.column_stack([y[1:-1], y[:-2], np.ones(len(y) - 2)])
    a1, a2, _ = np.linalg.lstsq(X, y[2:], rcond=None)[0]
    z = np.roots([1.0, -a1, -a2]).astype(complex)
    s = np.log(z[np.argmax(np.abs(z))]) / dt
    wn = abs(s)
    return float(wn), float(-s.real / wn)


@register
class SliderForce(Scenario):
    name = "slider-force"
    description = "force control of a mass on a spring environment, laws fe/fd under a disturbance"
    default_duration = 2.0
    params = {
        "law": Param("fe", "", "control law", ("fe", "fd")),
        "m": Param(1.0, "kg", "slider mass", bounds=POSITIVE),
        "k_e": Param(1000.0, "N/m", "environment stiffness", bounds=POSITIVE),
        "f_d": Param(10.0, "N", "desired force (step at t = 0)", bounds=POSITIVE),
        "f_dist": Param(1.0, "N", "unknown constant disturbance force", bounds=ANY),
        "kpf": Param(400.0, "1/s^2", "force error stiffness gain k_pf (ForceTask.kpf)", aliases=("k_pf",),
                     bounds=POSITIVE),
        "kvf": Param(16.0, "1/s", "force error damping gain k_vf (ForceTask.kvf)", aliases=("k_vf",),
                     bounds=NONNEGATIVE),
        "derivative": Param("velocity", "", "ė_f from k_e ẋ or from the measured force", ("velocity", "force")),
        "x_e": Param(0.1, "m", "wall position (the slider starts touching it)", bounds=ANY),
        "fit_window": Param(0.6, "s", "step-response window for omega_n, zeta", bounds=Bounds.at_least(0.05)),
        "average": AVERAGE,
        "dt": DT,
    }

    def min_duration(self, p: dict) -> float:
        # the step-response window from t = 0, then the steady-state window
        return p["fit_window"] + p["average"]

    def setup(self, p: dict, duration: float) -> Setup:
        robot = robots.load("slider1d", mass=p["m"])
        wall = robots.wall(p["x_e"], stiffness=p["k_e"])
        task = tasks.ForceTask(robot.tool_frame, direction=(1.0, 0.0, 0.0), f_d=p["f_d"], law=p["law"],
                               k_e=p["k_e"], kpf=p["kpf"], kvf=p["kvf"], derivative=p["derivative"])
        ctrl = make_controller(robot, [task, tasks.TorqueLimit()], p)
        sim = make_simulation(robot, [wall], p, q0=[p["x_e"]])
        dof = sim.mj.dof_adr[0]

        def hook(t, _ctrl):
            sim.data.qfrc_applied[dof] = -p["f_dist"]  # resists the push; unknown to the controller

        return Setup(robot, ctrl, sim, hook, None, context={"task": task})

    @staticmethod
    def predictions(p: dict) -> tuple[float, float, float]:
        ke, m, kpf, kvf, fdist = p["k_e"], p["m"], p["kpf"], p["kvf"], p["f_dist"]
        if p["law"] == "fe":
            e_ss = ke * fdist / (kpf * m)
            wn = math.sqrt(kpf)
        else:
            e_ss = fdist / (kpf * m / ke + 1.0)
            wn = math.sqrt(kpf + ke / m)
        return e_ss, wn, kvf / (2.0 * wn)

    def evaluate(self, st: Setup, log, p: dict) -> dict:
        f = log.surface_force[:, 0]
        f_ss = float(np.mean(f[log.last(p["average"])]))
        e_ss = p["f_d"] - f_ss
        e_pred, wn_pred, zeta_pred = self.predictions(p)
        window = (log.t > 2 * p["dt"]) & (log.t <= p["fit_window"])
        wn, zeta = second_order_fit(f[window] - f_ss, p["dt"])
        return {
            "e_ss": Metric(e_ss, e_pred, 0.02, "rel", "N"),
            "omega_n": Metric(wn, wn_pred, 0.05, "rel", "rad/s"),
            "zeta": Metric(zeta, zeta_pred, 0.05, "rel", ""),
        }
