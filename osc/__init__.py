"""QP-based whole-body operational-space control (controller core, MuJoCo validation, CLI)."""

from . import _proxsuite  # noqa: F401  (first: ProxSuite's bit-reproducible build)
from .controller import Controller, StepResult
from .formulation import Formulation
from .robot_data import RobotData
from .solvers import ProxQPSolver, QpsolversSolver

__all__ = ["Controller", "StepResult", "Formulation", "RobotData", "ProxQPSolver", "QpsolversSolver"]
__version__ = "0.1.0"
