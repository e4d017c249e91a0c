"""QP-based whole-body operational-space control: the controller (this package's top level, which
needs numpy, pinocchio and ProxSuite only), MuJoCo validation and benchmarks (subpackages)."""

from . import _proxsuite  # noqa: F401  (first: ProxSuite's bit-reproducible build for Python-side solves)

try:
    from . import _core
except ImportError as exc:  # pragma: no cover - a broken install
    raise ImportError(f"osc._core, the compiled core of the controller, cannot be imported ({exc}); reinstall "
                      "with `pip install -e .` (it needs a C++17 compiler, see README.md)") from exc

from .controller import Controller, Status, StepResult
from .robot_data import RobotData
from .solvers import ProxQPSolver, QpsolversSolver, QPSolution, QPSolver

__all__ = ["Controller", "StepResult", "Status", "RobotData", "ProxQPSolver", "QpsolversSolver", "QPSolution", "QPSolver"]
__version__ = "0.2.0"
