"""What a validation scenario is: parameters, a closed-loop run, metrics with pass criteria.

A scenario declares its parameters (name, default, unit, help), builds a robot, a scene
and a controller from the parameters in force, runs them in MuJoCo, and computes its
metrics from the log. Every expected value is computed from the parameters in force;
nothing is stored.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Callable

__all__ = ["Param", "Params", "Metric", "Scenario", "ScenarioResult", "Setup", "register", "get", "names",
           "parse_overrides"]


@dataclass(frozen=True)
class Param:
    """A scenario parameter: default (its type is the parameter's), unit, help, allowed values.

    ``aliases``: former names of the parameter, still accepted by ``--set`` and by the
    parameters' dict (:class:`Params`), so that command lines written before a rename keep working.
    """

    default: Any
    unit: str = ""
    help: str = ""
    choices: tuple | None = None
    aliases: tuple = ()

    def with_default(self, default: Any) -> "Param":
        """The same parameter with another default."""
        return replace(self, default=default)

    def parse(self, name: str, text: str) -> Any:
        """Convert a ``--set`` string to the type of the default; ``ValueError`` naming the parameter."""
        kind = type(self.default)
        try:
            if kind is bool:
                low = text.strip().lower()
                if low not in ("1", "0", "true", "false", "yes", "no"):
                    raise ValueError(text)
                value = low in ("1", "true", "yes")
            elif kind is int:
                value = int(text)
            elif kind is float:
                value = float(text)
            else:
                value = text
        except ValueError:
            raise ValueError(f"parameter {name!r} expects a {kind.__name__} [{self.unit}], got {text!r}") from None
        if isinstance(value, float) and not math.isfinite(value):
            raise ValueError(f"parameter {name!r} must be finite, got {text!r}")
        if self.choices is not None and value not in self.choices:
            raise ValueError(f"parameter {name!r} must be one of {self.choices}, got {value!r}")
        return value


class Params(dict):
    """The parameters in force, by name (what :meth:`Scenario.resolve` returns): a plain dict whose
    keys are the parameters' names, except that a former name (:attr:`Param.aliases`) reads and
    writes the parameter it now names."""

    aliases: dict[str, str] = {}  # (a class default too: copy and pickle set the items before the state)

    def __init__(self, values: dict, aliases: dict[str, str] | None = None) -> None:
        super().__init__(values)
        self.aliases = dict(aliases or {})

    def _key(self, key):
        return self.aliases.get(key, key)

    def __getitem__(self, key):
        return super().__getitem__(self._key(key))

    def __setitem__(self, key, value) -> None:
        super().__setitem__(self._key(key), value)

    def __contains__(self, key) -> bool:
        return super().__contains__(self._key(key))

    def get(self, key, default=None):
        return super().get(self._key(key), default)


def former_names(params: dict[str, Param]) -> dict[str, str]:
    """``{former name: name}`` of a scenario's parameters."""
    return {old: key for key, p in params.items() for old in p.aliases}


@dataclass(frozen=True)
class Metric:
    """A measured number beside its prediction.

    ``mode="abs"``: pass if ``|measured − expected| ≤ tolerance``;
    ``mode="rel"``: pass if ``|measured − expected| ≤ tolerance · |expected|``;
    ``mode="le"``: pass if ``measured ≤ expected`` (an upper bound; ``tolerance`` unused).
    """

    measured: float
    expected: float
    tolerance: float
    mode: str = "abs"
    unit: str = ""

    @property
    def passed(self) -> bool:
        m, e, tol = self.measured, self.expected, self.tolerance
        if not math.isfinite(m):
            return False
        if self.mode == "le":
            return m <= e
        if self.mode == "rel":
            return abs(m - e) <= tol * abs(e)
        return abs(m - e) <= tol

    def criterion(self) -> str:
        if self.mode == "le":
            return f"≤ {self.expected:.4g}"
        if self.mode == "rel":
            return f"{self.expected:.6g} ± {100 * self.tolerance:.3g} %"
        if self.expected == 0.0:
            return f"≤ {self.tolerance:.4g}"
        return f"{self.expected:.4g} ± {self.tolerance:.3g}"

    def as_dict(self) -> dict:
        return {
            "measured": float(self.measured),
            "expected": float(self.expected),
            "tolerance": float(self.tolerance),
            "pass": bool(self.passed),
            "mode": self.mode,
            "unit": self.unit,
        }


@dataclass
class Setup:
    """Everything a closed-loop run needs, built from the parameters in force."""

    robot: Any
    controller: Any
    sim: Any
    hook: Callable | None = None
    record: Callable | None = None
    sensors: Callable | None = None
    context: dict = field(default_factory=dict)
    #: actuation delay [ticks] (see :func:`osc.validation.harness.run_closed_loop`)
    delay: int = 0

    def run(self, duration: float, *, sensors: Callable | None = None, record: Callable | None = None,
            progress: bool = False):
        """The closed loop of this setup for ``duration`` [s] (its hook, sensors, record and delay; ``sensors``
        and ``record`` replace the setup's own when given); the :class:`~osc.validation.harness.Log`."""
        from osc.validation.harness import run_closed_loop

        return run_closed_loop(self.sim, self.controller, duration, hook=self.hook,
                               sensors=self.sensors if sensors is None else sensors,
                               record=self.record if record is None else record, progress=progress,
                               delay=self.delay)


@dataclass
class ScenarioResult:
    scenario: str
    params: dict
    metrics: dict[str, Metric]
    log: Any
    info: dict = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        return all(m.passed for m in self.metrics.values())

    def as_dict(self) -> dict:
        return {
            "scenario": self.scenario,
            "params": self.params,
            "metrics": {k: m.as_dict() for k, m in self.metrics.items()},
            "passed": self.passed,
            "info": self.info,
        }

    def table(self) -> str:
        rows = [f"{'metric':<20} {'measured':>12} {'expected':>24} {'unit':<6} {'':<4}"]
        for name, m in self.metrics.items():
            rows.append(
                f"{name:<20} {m.measured:>12.6g} {m.criterion():>24} {m.unit:<6} {'PASS' if m.passed else 'FAIL'}"
            )
        rows.append(f"{'=> ' + ('PASS' if self.passed else 'FAIL'):<20}")
        return "\n".join(rows)


class Scenario:
    """Base class: subclasses set ``name``, ``description``, ``params`` and implement ``run``."""

    name: str = ""
    description: str = ""
    params: dict[str, Param] = {}
    default_duration: float = 1.0

    def resolve(self, overrides: dict | None = None) -> Params:
        """The parameters in force: the defaults with ``overrides`` (strings are parsed to the
        default's type; a parameter's former name is accepted for it)."""
        renamed = former_names(self.params)
        values = Params({k: p.default for k, p in self.params.items()}, renamed)
        for key, value in (overrides or {}).items():
            key = renamed.get(key, key)
            if key not in self.params:
                import difflib

                close = difflib.get_close_matches(key, self.params, n=3)
                hint = f" (did you mean {', '.join(close)}?)" if close else ""
                raise KeyError(f"scenario {self.name!r} has no parameter {key!r}{hint}; see --params")
            p = self.params[key]
            values[key] = p.parse(key, value) if isinstance(value, str) else value
        return values

    def setup(self, params: dict, duration: float) -> Setup:  # pragma: no cover
        """Robot, scene, controller and reference hook for the parameters in force."""
        raise NotImplementedError

    def evaluate(self, setup: Setup, log, params: dict) -> dict[str, Metric]:  # pragma: no cover
        """Metrics of a closed-loop log."""
        raise NotImplementedError

    def run(self, params: dict, duration: float, progress: bool = False) -> ScenarioResult:
        from .common import timing_info

        st = self.setup(params, duration)
        log = st.run(duration, progress=progress)
        metrics = self.evaluate(st, log, params)
        return ScenarioResult(self.name, params, metrics, log, timing_info(log, st.controller))

    def __call__(self, overrides: dict | None = None, duration: float | None = None, progress: bool = False):
        params = self.resolve(overrides)
        duration = self.default_duration if duration is None else float(duration)
        if not duration > 0:
            raise ValueError(f"duration must be > 0 [s], got {duration!r}")
        return self.run(params, duration, progress)


_REGISTRY: dict[str, Callable[[], Scenario]] = {}


def register(cls):
    _REGISTRY[cls.name] = cls
    return cls


def get(name: str) -> Scenario:
    if name not in _REGISTRY:
        import difflib

        close = difflib.get_close_matches(name, _REGISTRY, n=3)
        hint = f" (did you mean {', '.join(close)}?)" if close else ""
        raise KeyError(f"unknown scenario {name!r}{hint}; available: {', '.join(names())}")
    return _REGISTRY[name]()


def names() -> list[str]:
    return sorted(_REGISTRY)


def parse_overrides(items: list[str]) -> dict[str, str]:
    out = {}
    for item in items:
        if "=" not in item:
            raise ValueError(f"--set expects key=value, got {item!r}")
        k, v = item.split("=", 1)
        out[k.strip()] = v.strip()
    return out
