"""Named MuJoCo validation scenarios (``osc validate NAME``)."""

from . import (  # noqa: F401
    arm_press,
    cartesian2d_slope,
    collision,
    faults,
    go2_lift_leg,
    hold,
    panda_force,
    panda_impedance,
    panda_reach,
    peer_scenarios,
    priority,
    slider_force,
    slider_stiffness,
    stand,
    walk,
    whole_body_push,
)
from .base import Metric, Param, Params, Scenario, ScenarioResult, former_names, get, names, parse_overrides

__all__ = ["Metric", "Param", "Params", "Scenario", "ScenarioResult", "former_names", "get", "names",
           "parse_overrides"]
