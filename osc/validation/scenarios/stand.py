"""``talos-stand``, ``g1-stand``, ``go2-stand``: standing on all feet while the CoM sways.

The robot starts at rest in its standing posture (``robot.q_home``, feet on the floor) and
runs the balance stack of :mod:`.whole_body`; the CoM reference sways sideways,
``c_r(t) = c_0 + [0, A σ(t) sin ωt, 0]`` (ω = 2π·frequency, σ rising smoothly from 0 to 1 over
``ramp`` seconds so that the reference starts at rest; exact velocity and acceleration as
feedforward). The defaults follow the peers' S3 numbers (``../shared/peers/common.py``: μ = 0.3,
f ∈ [5, 1000] N, contact K_P = 10, CoM K_P = 10 weight 1, posture K_P = 10, A = 3 cm at 0.5 Hz)
except for three weights: posture 1e-3 instead of 0.1 and a base-orientation task (weight 1)
— with S3's posture weight the posture fights the sway and the CoM lags by ~8 mm (PlaCo
reports 9.7 mm on S3) — and a force regularisation of 1e-9 on moment-scaled wrenches (S3's
1e-5 trades CoM tracking for an even force share). ``s3`` is S3 exactly, for benchmarks.

The floor is MuJoCo's with elliptic cones and ``impratio`` 10 (MuJoCo's advice against slip):
its friction is soft, so a foot under a tangential load creeps at a speed proportional to
the load — with the default pyramidal cone and ``impratio`` 1 the G1's feet creep 4 mm
back and forth with the sway while the ratio ‖f_t‖/f_n stays below 0.14.

The run starts at rest in equilibrium: the robot is lowered into MuJoCo's soft floor until the
floor carries its weight (:func:`.whole_body.resting_start`, ~0.6 mm for Talos).

Metrics (MuJoCo's own measurements): ``com_rms`` [m] (MuJoCo's CoM vs the reference, all
three axes, after ``settle``); from the first tick at which the floor carries 95 % of the
weight (the model starts at zero penetration; that takes ~2 ms) to the end: ``foot_slip`` [m]
(largest horizontal displacement of a foot body), ``friction_ok`` (largest ``‖f_t‖/f_n`` of any
single robot–floor contact point, ≤ the controller's μ); ``max_torque_ratio`` (max
|τ_i| / τ_max,i of the QP's torque before the clamp, over the run).
"""

from __future__ import annotations

import numpy as np

import robots
from osc.validation.metrics import foot_slip, friction_ratio, max_torque_ratio, reference_at, rms, tick_at

from .base import NONNEGATIVE, POSITIVE, Bounds, Metric, Param, Scenario, Setup, register
from .common import make_controller, make_simulation, reference_hook, run_params
from .whole_body import balance_stack, contact_recorder, resting_start

#: the entries of :func:`balance_params` that only the CoM sway uses
SWAY = ("amplitude", "frequency", "ramp", "settle")


def sway(amplitude: float, omega: float, c0: np.ndarray, axis: int = 1, ramp: float = 0.0):
    """``c(t) = c0 + A σ(t) sin(ωt) e_axis`` with its exact velocity and acceleration; ``σ`` rises
    smoothly (``3s² − 2s³``, ``s = t / ramp``) from 0 to 1 over ``ramp`` seconds, so the
    reference starts at rest like the robot (no initial velocity error)."""
    e = np.zeros(3)
    e[axis] = 1.0

    def ref(t):
        if ramp > 0 and t < ramp:
            x = t / ramp
            sig, dsig, ddsig = 3 * x**2 - 2 * x**3, (6 * x - 6 * x**2) / ramp, (6 - 12 * x) / ramp**2
        else:
            sig, dsig, ddsig = 1.0, 0.0, 0.0
        s, c = np.sin(omega * t), np.cos(omega * t)
        p = sig * s
        dp = dsig * s + sig * omega * c
        ddp = ddsig * s + 2 * dsig * omega * c - sig * omega**2 * s
        return c0 + amplitude * p * e, amplitude * dp * e, amplitude * ddp * e

    return ref


def balance_params(*, with_sway: bool = True, **defaults) -> dict:
    """The balance stack's parameters (:func:`.whole_body.balance_stack`: each task's gain and weight
    named ``<task>_<attribute>``), MuJoCo's floor, the CoM sway (unless ``with_sway`` is false) and
    the run parameters; ``defaults`` overrides their defaults."""
    p = {
        "amplitude": Param(0.03, "m", "CoM sway amplitude (sideways, world y)", bounds=NONNEGATIVE),
        "frequency": Param(0.5, "Hz", "CoM sway frequency", bounds=NONNEGATIVE),
        "mu": Param(0.3, "", "friction coefficient of the controller's contact cones", bounds=POSITIVE),
        "floor_friction": Param(1.0, "", "MuJoCo's friction coefficient of the floor", bounds=NONNEGATIVE),
        "floor_impratio": Param(10.0, "", "MuJoCo's frictional-to-normal impedance ratio", bounds=POSITIVE),
        "floor_cone": Param("elliptic", "", "MuJoCo's friction cone", ("pyramidal", "elliptic")),
        "floor_solimp0": Param(0.9, "", "MuJoCo's solimp d0 of the floor contact (0.9 default; → 1 is harder)",
                               bounds=Bounds(0.0, 1.0, low_open=True, high_open=True)),
        "f_min": Param(5.0, "N", "minimum normal force per contact", bounds=NONNEGATIVE),
        "f_max": Param(1000.0, "N", "maximum normal force per contact", bounds=POSITIVE),
        "contact_kp": Param(10.0, "1/s^2", "rigid-contact stabilisation gain", aliases=("kp_contact",),
                            bounds=NONNEGATIVE),
        "com_kp": Param(10.0, "1/s^2", "CoM task stiffness", aliases=("kp_com",), bounds=POSITIVE),
        "com_weight": Param(1.0, "", "CoM task weight", aliases=("w_com",), bounds=POSITIVE),
        "posture_kp": Param(10.0, "1/s^2", "posture task stiffness", aliases=("kp_posture",), bounds=POSITIVE),
        "posture_weight": Param(1e-3, "", "posture task weight", aliases=("w_posture",), bounds=POSITIVE),
        "force_weight": Param(1e-5, "", "contact force regularisation weight", aliases=("w_force",), bounds=POSITIVE),
        "force_reg": Param("tsid", "", "force regularisation: towards an even share with CoP-scaled moments, or TSID's rows",
                           ("cop", "tsid")),
        "base_weight": Param(1.0, "", "base orientation task weight (0: no task)", aliases=("w_base",),
                             bounds=NONNEGATIVE),
        "base_kp": Param(10.0, "1/s^2", "base orientation task stiffness", aliases=("kp_base",), bounds=POSITIVE),
        "ramp": Param(1.0, "s", "the sway amplitude rises smoothly from 0 over `ramp` seconds", bounds=NONNEGATIVE),
        "settle": Param(1.0, "s", "com_rms ignores the first `settle` seconds", bounds=NONNEGATIVE),
        **run_params(),
    }
    if not with_sway:
        for k in SWAY:
            del p[k]
    for k, v in defaults.items():
        p[k] = p[k].with_default(v)
    return p


def floor(p: dict) -> robots.Ground:
    d0 = p["floor_solimp0"]
    return robots.Ground(friction=p["floor_friction"], impratio=p["floor_impratio"], cone=p["floor_cone"],
                         solimp=(d0, max(d0, 0.95), 0.001, 0.5, 2.0))


class _Stand(Scenario):
    robot_name = ""
    default_duration = 3.0

    def setup(self, p: dict, duration: float) -> Setup:
        robot = robots.load(self.robot_name)
        _contacts, com, _posture, _forces, stack = balance_stack(robot, p)
        ctrl = make_controller(robot, stack, p)
        dt = p["dt"]
        hook, C = reference_hook(sway(p["amplitude"], 2 * np.pi * p["frequency"], com.c_ref.copy(), ramp=p["ramp"]),
                                 duration, dt, com.set_reference)
        sim = make_simulation(robot, [floor(p)], p)
        resting_start(sim)
        return Setup(robot, ctrl, sim, hook, contact_recorder(sim), context={"C": C, "dt": dt})

    def evaluate(self, st: Setup, log, p: dict) -> dict:
        return balance_metrics(st, log, p)


def balance_metrics(st: Setup, log, p: dict) -> dict:
    mask = log.after(p["settle"])
    com_err = reference_at(st.context["C"], log, st.context["dt"])[mask] - log.extra["com"][mask]
    return {
        "com_rms": Metric(rms(com_err), 0.0, 5e-3, "abs", "m"),
        "foot_slip": Metric(foot_slip(log, st.robot), 0.0, 1e-3, "abs", "m"),
        "friction_ok": Metric(friction_ratio(log, st.robot), p["mu"], 0.0, "le", ""),
        "max_torque_ratio": max_torque_ratio(log),
    }


@register
class TalosStand(_Stand):
    name = "talos-stand"
    description = "Talos on two 6-D sole contacts, CoM sways ±3 cm sideways at 0.5 Hz (S3 gains, tuned weights)"
    robot_name = "talos"
    params = balance_params()


@register
class G1Stand(_Stand):
    name = "g1-stand"
    description = "Unitree G1 on two 6-D sole contacts, CoM sways ±3 cm sideways at 0.5 Hz"
    robot_name = "g1"
    params = balance_params()


@register
class Go2Stand(_Stand):
    name = "go2-stand"
    description = "Unitree Go2 on four point feet, body (CoM) sways ±3 cm sideways at 0.5 Hz"
    robot_name = "go2"
    params = balance_params(f_min=1.0)


@register
class PeerS3(_Stand):
    """The peers' S3 (``../shared/peers``: ``bench_tsid.py`` ``TsidTalos``), for benchmarks.

    Talos at ``half_sitting`` on two rigid 6-D sole contacts (μ = 0.3, f ∈ [5, 1000] N, K_P = 10),
    a CoM task (K_P = 10, weight 1) whose reference sways ±3 cm in y at 0.5 Hz from t = 0 (no
    ramp), a posture task (K_P = 10, weight 0.1), TSID's force regularisation (weight 1e-5,
    towards zero, rows weighted [1, 1, 1e-3, 2, 2, 2]) and the torque limits; no base
    orientation task. The peers integrate the QP's own q̈; here MuJoCo closes the loop.
    Metrics: [com_err_at_2s] and [com_err_max_1to2s] (MuJoCo's CoM against the reference, what the
    peers report; informational bounds of 2 cm), [foot_slip], [max_torque_ratio]. With these
    weights the posture task holds the sway back (PlaCo reports 9.7 mm CoM error on S3);
    ``talos-stand`` is the tuned stack.
    """

    name = "s3"
    description = "The peers' S3: Talos, two 6-D sole contacts, CoM sway ±3 cm at 0.5 Hz, TSID's weights"
    robot_name = "talos"
    default_duration = 2.1
    params = {k: v for k, v in balance_params(posture_weight=0.1, force_weight=1e-5, base_weight=0.0, ramp=0.0,
                                              force_reg="tsid").items() if k not in ("settle",)}

    def min_duration(self, p: dict) -> float:
        # the CoM error at t = 2 s (and over 1–2 s) is what the peers report
        return 2.0 + p["dt"]

    def evaluate(self, st: Setup, log, p: dict) -> dict:
        dt = st.context["dt"]
        err = np.linalg.norm(reference_at(st.context["C"], log, dt) - log.extra["com"], axis=1)
        i2 = tick_at(log, 2.0, dt)
        window = log.between(1.0, 2.0)
        return {
            "com_err_at_2s": Metric(float(err[i2]), 0.0, 0.02, "abs", "m"),
            "com_err_max_1to2s": Metric(float(err[window].max()), 0.0, 0.02, "abs", "m"),
            "foot_slip": Metric(foot_slip(log, st.robot), 0.0, 1e-3, "abs", "m"),
            "max_torque_ratio": max_torque_ratio(log),
        }
