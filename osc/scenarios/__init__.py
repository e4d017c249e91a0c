"""Named MuJoCo validation scenarios (``osc validate NAME``)."""

from . import hold, panda_reach  # noqa: F401  (registration)
from .base import Metric, Param, Scenario, ScenarioResult, get, names, parse_overrides

__all__ = ["Metric", "Param", "Scenario", "ScenarioResult", "get", "names", "parse_overrides"]
