"""The centre of mass of a walk from its ZMP plan: the linear inverted pendulum and its divergent component.

With the CoM at a constant height ``z_c`` above flat ground the horizontal dynamics are the linear
inverted pendulum (Kajita et al. 2001)::

    c̈ = ω² (c − p),     ω = √(g / z_c)

with ``p`` the ZMP (centre of pressure of the contact forces). Its divergent component of motion
(capture point) ``ξ = c + ċ/ω`` obeys ``ξ̇ = ω (ξ − p)``: unstable forwards, stable backwards. Given the
whole ZMP plan, the only bounded DCM is the backward integral ``ξ(t) = ω ∫_t^∞ e^{−ω(s−t)} p(s) ds``
(Englsberger et al. 2015), and the CoM follows it stably, ``ċ = −ω (c − ξ)``. Both are integrated here
exactly for a ZMP held constant over each sample (the plan is sampled at the control period), so the
returned ``(c, ċ, c̈)`` satisfy ``c̈ = ω² (c − p)`` to round-off at every sample, with ``c̈`` continuous
wherever ``p`` is (a piecewise-linear ZMP plan gives the contact forces no jump).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["GRAVITY", "omega", "com_from_zmp", "zmp_plan"]

GRAVITY = 9.81


def omega(z_c: float, g: float = GRAVITY) -> float:
    """The pendulum's rate ``ω = √(g / z_c)`` [1/s] for a CoM height ``z_c`` [m] (> 0)."""
    if not (math.isfinite(z_c) and z_c > 0):
        raise ValueError(f"the CoM height z_c must be finite and > 0 [m], got {z_c!r}")
    return math.sqrt(g / z_c)


def zmp_plan(times: np.ndarray, knots_t: np.ndarray, knots_p: np.ndarray) -> np.ndarray:
    """The piecewise-linear ZMP through ``knots_p`` (k × 2) at ``knots_t`` (k, increasing) sampled at
    ``times``; held at the first and last knot outside them."""
    knots_t = np.asarray(knots_t, dtype=float)
    if np.any(np.diff(knots_t) < 0):
        raise ValueError("the ZMP knots' times must not decrease")
    return np.column_stack([np.interp(times, knots_t, np.asarray(knots_p)[:, i]) for i in range(2)])


def com_from_zmp(p: np.ndarray, dt: float, z_c: float, c0: np.ndarray | None = None,
                 g: float = GRAVITY) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The CoM trajectory that realises the ZMP samples ``p`` (n × 2, one every ``dt`` seconds).

    Args:
        p: the ZMP plan [m] (n × 2, world x, y), held after its last sample (the robot ends at rest over it).
        dt: the sampling period [s] (> 0).
        z_c: the CoM height [m] above the ground (constant).
        c0: the CoM's horizontal position at the first sample [m], where it starts at rest: the ZMP's first
            constant run (the plan's initial hold) is moved by an offset fading linearly to zero over the hold
            (so the ZMP stays continuous) that puts the DCM at ``c0`` too (a few millimetres after a hold of a
            few ``1/ω``; the input ``p`` is not changed, the returned ``c̈`` is the pendulum's with the moved
            ZMP). Default: the CoM starts at the DCM of the plan as given.
        g: gravity [m/s²].

    Returns:
        ``(c, ċ, c̈, ξ)``: the CoM [m], its velocity [m/s] and acceleration [m/s²] and the DCM [m], each n × 2.

    Raises:
        ValueError: when ``dt`` or ``z_c`` is not finite and > 0, or ``p`` is not n × 2.
    """
    p = np.asarray(p, dtype=float)
    if p.ndim != 2 or p.shape[1] != 2 or not len(p):
        raise ValueError(f"the ZMP plan must be n × 2, got shape {p.shape}")
    if not (math.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be finite and > 0 [s], got {dt!r}")
    w = omega(z_c, g)
    a = math.exp(-w * dt)
    n = len(p)
    def dcm(p: np.ndarray) -> np.ndarray:
        xi = np.empty_like(p)
        xi[-1] = p[-1]  # at rest over the last ZMP sample
        for k in range(n - 2, -1, -1):  # ξ_k = p_k + e^{−ω dt} (ξ_{k+1} − p_k): exact for p held over [k, k+1)
            xi[k] = p[k] + a * (xi[k + 1] - p[k])
        return xi

    xi = dcm(p)
    if c0 is not None:  # start at rest at c0: move the initial hold so that ξ(0) = c0
        c0 = np.asarray(c0, dtype=float)[:2]
        hold = int(np.argmax(np.any(np.abs(p - p[0]) > 1e-12, axis=1))) or n
        ramp = 1.0 - np.arange(hold) / hold  # the move fades out over the hold: the ZMP stays continuous
        gain = float(np.sum((1.0 - a) * a ** np.arange(hold) * ramp))  # ξ(0) per metre of the move
        p = p.copy()
        p[:hold] += np.outer(ramp, (c0 - xi[0]) / gain)
        xi = dcm(p)
    c = np.empty_like(p)
    c[0] = xi[0]
    # c(t) over a sample: ξ(t) = p + (ξ_k − p) e^{ω t},  ċ = ω (ξ − c)  ⇒
    # c_{k+1} = p + (ξ_k − p) (e^{ω dt} − e^{−ω dt})/2 + (c_k − p) e^{−ω dt}
    sh = 0.5 * (1.0 / a - a)
    for k in range(n - 1):
        c[k + 1] = p[k] + (xi[k] - p[k]) * sh + (c[k] - p[k]) * a
    cd = w * (xi - c)
    cdd = w * w * (c - p)
    return c, cd, cdd, xi
