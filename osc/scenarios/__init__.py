"""Named MuJoCo validation scenarios (``osc validate NAME``)."""

from . import cartesian2d_slope, faults, hold, panda_force, panda_impedance, panda_reach, slider_force, slider_stiffness  # noqa: F401
from .base import Metric, Param, Scenario, ScenarioResult, get, names, parse_overrides

__all__ = ["Metric", "Param", "Scenario", "ScenarioResult", "get", "names", "parse_overrides"]
