"""What a validation scenario is: parameters, a closed-loop run, metrics with pass criteria.

A scenario declares its parameters (name, default, unit, help), builds a robot, a scene
and a controller from the parameters in force, runs them in MuJoCo, and computes its
metrics from the log. Every expected value is computed from the parameters in force;
nothing is stored.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field, replace
from typing import Any, Callable

import numpy as np

__all__ = ["ANY", "FRACTION", "MIN_WINDOW_TICKS", "MODEL_ERRORS", "NONNEGATIVE", "POSITIVE", "WORLD", "Bounds",
           "Metric", "Param", "Params", "Scenario", "ScenarioResult", "Setup", "get", "names", "parse_overrides",
           "register", "with_world"]


@dataclass(frozen=True)
class Bounds:
    """The accepted range of a numeric :class:`Param`: from ``low`` to ``high`` (``None``: unbounded
    on that side), each end included unless ``low_open`` / ``high_open``.

    ``str()`` is how a range is shown (``--params``, error messages): ``> 0``, ``>= 0``, ``<= 1``,
    ``in [0, 1]``, ``in (-1, 1]``, ``any``. The usual ones are :data:`ANY`, :data:`POSITIVE`,
    :data:`NONNEGATIVE` and :data:`FRACTION`; :meth:`above` and :meth:`at_least` make the others.
    """

    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False

    def __post_init__(self) -> None:
        if self.low is not None and self.high is not None and not self.low <= self.high:
            raise ValueError(f"Bounds: low {self.low!r} > high {self.high!r}")

    @classmethod
    def above(cls, low: float) -> Bounds:
        """``> low``."""
        return cls(low, low_open=True)

    @classmethod
    def at_least(cls, low: float) -> Bounds:
        """``>= low``."""
        return cls(low)

    def __contains__(self, x) -> bool:
        below = self.low is not None and (x <= self.low if self.low_open else x < self.low)
        above = self.high is not None and (x >= self.high if self.high_open else x > self.high)
        return not (below or above)

    def __str__(self) -> str:
        lo, hi = self.low, self.high
        if lo is None and hi is None:
            return "any"
        if hi is None:
            return f"{'>' if self.low_open else '>='} {lo:g}"
        if lo is None:
            return f"{'<' if self.high_open else '<='} {hi:g}"
        return f"in {'(' if self.low_open else '['}{lo:g}, {hi:g}{')' if self.high_open else ']'}"


#: any finite value (a position, a signed force, …): declared unbounded
ANY = Bounds()
#: ``> 0``: gains, stiffnesses, masses, radii, periods, pass thresholds
POSITIVE = Bounds.above(0.0)
#: ``>= 0``: times, durations, dampings, friction coefficients
NONNEGATIVE = Bounds.at_least(0.0)
#: ``in [0, 1]``
FRACTION = Bounds(0.0, 1.0)


#: the smallest metric window [ticks] :meth:`Scenario.min_duration` asks for by default
MIN_WINDOW_TICKS = 10


def _article(word: str) -> str:
    return "an" if word[:1] in "aeiou" else "a"


@dataclass(frozen=True)
class Param:
    """A scenario parameter: default (its type is the parameter's), unit, help, allowed values.

    ``choices``: the allowed values (a tuple, or a function returning it, for a set known only at run
    time, e.g. the installed QP solvers). ``bounds``: the accepted range of a numeric parameter
    (:class:`Bounds`; ``None``: not declared, nothing checked beyond finiteness). Both are checked
    by :meth:`check` for values from ``--set`` (:meth:`parse`) and from Python
    (:meth:`Scenario.resolve`).

    ``aliases``: former names of the parameter, still accepted by ``--set`` and by the
    parameters' dict (:class:`Params`), so that command lines written before a rename keep working.
    """

    default: Any
    unit: str = ""
    help: str = ""
    choices: tuple | Callable[[], tuple] | None = None
    aliases: tuple = ()
    bounds: Bounds | None = None

    def with_default(self, default: Any) -> "Param":
        """The same parameter with another default."""
        return replace(self, default=default)

    def allowed(self) -> tuple | None:
        """The allowed values (``choices``, called if it is a function), or ``None``."""
        return self.choices() if callable(self.choices) else self.choices

    def accepted(self) -> str:
        """The accepted values in words: ``one of a, b``, ``true/false``, the bounds (``> 0``), ``any``."""
        allowed = self.allowed()
        if allowed is not None:
            return "one of " + ", ".join(map(str, allowed))
        if type(self.default) is bool:
            return "true/false"
        if self.bounds is not None:
            return str(self.bounds)
        return "any"

    def _unit(self) -> str:
        return f" [{self.unit}]" if self.unit else ""

    def _expects(self, name: str, value: Any) -> ValueError:
        kind = type(self.default).__name__
        rng = "" if self.bounds is None or type(self.default) is bool else f" {self.bounds}"
        return ValueError(f"parameter {name!r} expects {_article(kind)} {kind}{rng}{self._unit()}, got {value!r}")

    def parse(self, name: str, text: str) -> Any:
        """Convert a ``--set`` string to the type of the default and :meth:`check` it; ``ValueError``
        naming the parameter, the value and the accepted range."""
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
            raise self._expects(name, text) from None
        return self.check(name, value, text)

    def check(self, name: str, value: Any, text: str | None = None) -> Any:
        """``value`` converted to the parameter's type (an int for a float parameter, a whole float for
        an int one, 0/1 for a bool one) and checked: finite, one of the choices, inside the bounds;
        else a ``ValueError`` naming the parameter, the value (``text`` if given: what the user
        typed) and the accepted range."""
        kind = type(self.default)
        shown = value if text is None else text
        if kind is bool:
            if isinstance(value, str) or value not in (0, 1):
                raise self._expects(name, shown)
            value = bool(value)
        elif kind is int:
            if isinstance(value, bool) or not isinstance(value, numbers.Real):
                raise self._expects(name, shown)
            if not isinstance(value, numbers.Integral) and not (math.isfinite(value) and float(value).is_integer()):
                raise self._expects(name, shown)
            value = int(value)
        elif kind is float:
            if isinstance(value, bool) or not isinstance(value, numbers.Real):
                raise self._expects(name, shown)
            value = float(value)
            if not math.isfinite(value):
                rng = "" if self.bounds is None else f" {self.bounds}"
                raise ValueError(f"parameter {name!r} must be a finite number{rng}{self._unit()}, got {shown!r}")
        elif kind is str and not isinstance(value, str):
            raise self._expects(name, shown)
        allowed = self.allowed()
        if allowed is not None and value not in allowed:
            raise ValueError(f"parameter {name!r} must be one of {', '.join(map(str, allowed))}, got {shown!r}")
        if self.bounds is not None and kind in (int, float) and value not in self.bounds:
            raise ValueError(f"parameter {name!r} must be {self.bounds}{self._unit()}, got {shown!r}")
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
    ``mode="le"``: pass if ``measured ≤ expected`` (an upper bound; ``tolerance`` unused);
    ``mode="ge"``: pass if ``measured ≥ expected`` (a lower bound; ``tolerance`` unused).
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
        if self.mode == "ge":
            return m >= e
        if self.mode == "rel":
            return abs(m - e) <= tol * abs(e)
        return abs(m - e) <= tol

    def criterion(self) -> str:
        if self.mode == "le":
            return f"≤ {self.expected:.4g}"
        if self.mode == "ge":
            return f"≥ {self.expected:.4g}"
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


#: the model errors and the disturbance observer every scenario has (declared once, added to each
#: scenario's parameters): the controller's model is wrong, MuJoCo simulates the true robot
MODEL_ERRORS: dict[str, Param] = {
    "mass_error": Param(0.0, "", "relative error of every link mass and inertia in the controller's model "
                        "(+0.2: 20 % too heavy)", bounds=Bounds.above(-1.0)),
    "payload_error": Param(0.0, "", "relative error of the F/T payload's mass in the controller's model "
                           "(robots with a wrist sensor)", bounds=Bounds.above(-1.0)),
    "com_error": Param(0.0, "m", "shift of every link's centre of mass along its x axis in the controller's "
                       "model", bounds=ANY),
    "delay": Param(0, "ticks", "actuation delay (the torque of tick k is applied at tick k + delay)",
                   bounds=Bounds.at_least(0)),
    "observer": Param(0.0, "1/s", "K_O of the controller's disturbance observer (0: none)", bounds=NONNEGATIVE),
    "com_filter": Param(0.0, "s", "time constant of the controller's CoM-offset estimate from the feet's measured "
                        "wrench (0: none; legged robots: the run then simulates foot force sensors)",
                        bounds=NONNEGATIVE),
}


#: the world every scenario can be run in (declared once, added to each scenario's parameters where it does not
#: declare a parameter, or a former name, of that name itself): the simulated world differs, the controller and
#: the scenario's predictions keep the nominal one. The defaults change nothing. Where a knob acts on nothing
#: (no F/T reading the controller uses, no compliant surface, nothing frictional) it is a no-op, named in the
#: result's ``info["idle_knobs"]`` and by ``osc validate``.
WORLD: dict[str, Param] = {
    "friction_scale": Param(1.0, "", "factor on the simulated world's friction: every MuJoCo contact's and the "
                            "scene-side Coulomb friction of compliant surfaces (1: unchanged)", bounds=POSITIVE),
    "k_e_scale": Param(1.0, "", "factor on the simulated compliant surfaces' stiffness (1: unchanged; the "
                       "scenario's own k_e is what the controller and the predictions assume)", bounds=POSITIVE),
    "ft_noise": Param(0.0, "N", "σ of white noise on each axis of the F/T force reading the controller gets "
                      "(robots with a wrist sensor)", bounds=NONNEGATIVE),
    "push": Param(0.0, "N", "a horizontal push of this size, random heading, for 0.1 s at a random time in "
                  "[0.1, 0.8] of the run, on the base (floating base) or the middle joint's link (arms)",
                  bounds=NONNEGATIVE),
    "seed": Param(0, "", "seed of the world's randomness (push time and heading, F/T noise)",
                  bounds=Bounds.at_least(0)),
}


def with_world(st: Setup, params: dict, duration: float) -> list[str]:
    """Put the :data:`WORLD` knobs that act through the loop into ``st``: the F/T noise ``ft_noise`` (its
    sensors, :class:`~osc.validation.faults.SensorFaults`) and the ``push`` (its hook,
    :func:`~osc.validation.faults.random_push`), both drawn from ``seed``. (``friction_scale`` and ``k_e_scale``
    act on the simulation as it is built, :func:`.common.make_simulation`.) At their defaults nothing is changed.

    Args:
        st: the scenario's setup, before its run.
        params: the parameters in force.
        duration: the run's simulated time [s].

    Returns:
        The knobs set away from their default that act on nothing here (``ft_noise`` without an F/T reading the
        controller uses).
    """
    from osc.validation.faults import SensorFaults, random_push

    aliases = getattr(params, "aliases", {})

    def knob(name: str):  # a scenario's former name (fault-push's ``push``) is not the world knob
        return WORLD[name].default if name in aliases else params.get(name, WORLD[name].default)

    idle = []
    seed = int(knob("seed"))
    noise = float(knob("ft_noise"))
    if noise:
        reads = st.sensors is not None or getattr(st.controller, "needs_wrench", False)
        if st.sim.mj.ft_adr is None or not reads:
            idle.append("ft_noise")
        else:
            st.sensors = SensorFaults(force_std=noise, seed=[seed, 2], inner=st.sensors)
    magnitude = float(knob("push"))
    if magnitude:
        push, inner, sim = random_push(st.sim, magnitude, duration, [seed, 1]), st.hook, st.sim

        def hook(t, ctrl):
            push.apply(sim, t)
            if inner is not None:
                inner(t, ctrl)

        st.hook = hook
        st.context["world_push"] = push
    return idle


def with_foot_sensors(st: Setup) -> Callable:
    """The sensors callback of ``st`` (its own, or the wrist F/T reading when a task uses it) plus the
    feet's measured total wrench (``"contact_wrench"``, :meth:`~osc.validation.harness.Simulation.contact_wrench`)."""
    inner = st.sensors
    wrist = inner is None and st.sim.mj.ft_adr is not None and getattr(st.controller, "needs_wrench", False)

    def sensors(sim):
        out = dict(inner(sim)) if inner is not None else (sim.read_sensors() if wrist else {})
        out["contact_wrench"] = sim.contact_wrench()
        return out

    return sensors


class Scenario:
    """Base class: subclasses set ``name``, ``description``, ``params`` and implement ``run``.

    Every subclass's ``params`` also get :data:`MODEL_ERRORS` and :data:`WORLD` (where it does not declare a
    parameter, or a former name, of that name itself: e.g. ``fault-sensor``'s own ``seed``, ``fault-push``'s
    ``force``, formerly ``push``)."""

    name: str = ""
    description: str = ""
    params: dict[str, Param] = {}

    def __init_subclass__(cls, **kw) -> None:
        super().__init_subclass__(**kw)
        if "params" in cls.__dict__:
            taken = set(cls.params) | set(former_names(cls.params))  # a former name keeps its meaning
            cls.params = {**cls.params, **{k: v for k, v in {**MODEL_ERRORS, **WORLD}.items() if k not in taken}}
    default_duration: float = 1.0
    #: the video's camera ``(azimuth, elevation, distance)`` [deg, deg, m] (distance ``None``: from the model's
    #: extent) that frames this scenario; ``None``: the default (135, −20, auto); ``--camera`` overrides it
    camera: tuple[float, float, float | None] | None = None

    def resolve(self, overrides: dict | None = None) -> Params:
        """The parameters in force: the defaults with ``overrides`` (strings are parsed to the
        default's type, other values converted to it; either is checked against the parameter's
        choices and bounds, :meth:`Param.check`: ``ValueError`` naming the parameter, the value and
        the accepted range; ``KeyError`` for an unknown name; a parameter's former name is accepted
        for it)."""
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
            values[key] = p.parse(key, value) if isinstance(value, str) else p.check(key, value)
        return values

    def min_duration(self, params: dict) -> float:
        """The shortest meaningful duration [s] with the parameters in force: every window of
        :meth:`evaluate` holds ticks of the run.

        Default: the metrics start at ``settle`` (0 if the scenario has none) and need its
        steady-state window of ``average`` seconds (if it has one, else :data:`MIN_WINDOW_TICKS`
        ticks). Scenarios whose metrics look at other times (a push, a loss, ``t = 2 s``) override it.
        """
        dt = float(params.get("dt", 1e-3))
        start = float(params["settle"]) if "settle" in params else 0.0
        window = float(params["average"]) if "average" in params else MIN_WINDOW_TICKS * dt
        return start + window

    def check_duration(self, params: dict, duration: float | None = None, label: str = "duration") -> float:
        """``duration`` [s] (default :attr:`default_duration`) as a float if it is finite, > 0 and at
        least :meth:`min_duration` of ``params``; else a ``ValueError`` saying so (``label`` names
        it, e.g. ``--duration``)."""
        d = self.default_duration if duration is None else duration
        try:
            d = float(d)
        except (TypeError, ValueError):
            raise ValueError(f"{label} expects a number of seconds, got {duration!r}") from None
        if not (math.isfinite(d) and d > 0):
            raise ValueError(f"{label} must be a finite number > 0 [s], got {duration!r}")
        need = self.min_duration(params)
        if d < need - 1e-9:
            raise ValueError(f"{label} {d:g} s is too short for scenario {self.name!r}: with the parameters in force "
                             f"its metric windows need at least {need:.6g} s")
        return d

    def setup(self, params: dict, duration: float) -> Setup:  # pragma: no cover
        """Robot, scene, controller and reference hook for the parameters in force."""
        raise NotImplementedError

    def evaluate(self, setup: Setup, log, params: dict) -> dict[str, Metric]:  # pragma: no cover
        """Metrics of a closed-loop log."""
        raise NotImplementedError

    def run(self, params: dict, duration: float, progress: bool = False, video: dict | None = None,
            view: bool = False) -> ScenarioResult:
        """The closed loop and its metrics; ``video``: ``{"path", "size", "camera"}`` also renders it
        (:mod:`osc.validation.video`), ``view`` shows it in MuJoCo's viewer, paced to real time
        (:mod:`osc.validation.viewer`); either way the simulation carries the robot's visual meshes."""
        from .common import timing_info, visual_simulations

        from osc.validation.metrics import max_torque_rate, torque_rate

        if video is not None or view:
            with visual_simulations():
                st = self.setup(params, duration)
        else:
            st = self.setup(params, duration)
        closers = []
        if view:
            from osc.validation.viewer import Viewer

            st.record = Viewer(st.sim, st.controller, inner=st.record)
            closers.append(st.record)
        if video is not None:
            from osc.validation.video import VideoRecorder

            st.record = VideoRecorder(st.sim, video["path"], video.get("size", (1280, 720)),
                                      video.get("camera") or self.camera or (135.0, -20.0, None), inner=st.record,
                                      controller=st.controller)
            closers.append(st.record)
        idle = list(getattr(st.sim, "idle_knobs", ())) + with_world(st, params, duration)
        if not st.delay and params.get("delay", 0):
            st.delay = int(params["delay"])
        if params.get("com_filter", 0) and getattr(st.robot, "feet", None):
            st.sensors = with_foot_sensors(st)
        log = st.run(duration, progress=progress)
        for c in closers:
            c.close()
        metrics = self.evaluate(st, log, params)
        info = timing_info(log, st.controller)
        if idle:
            info["idle_knobs"] = idle
        # every scenario: the commanded torque's rate, checked against the robot interface's limit if it has one
        period = getattr(st.robot, "torque_rate_period", None)
        limit = getattr(st.robot, "torque_rate_limit", None)
        if limit is not None and "max_torque_rate" not in metrics:
            metrics["max_torque_rate"] = max_torque_rate(log, float(np.min(limit)), period=period)
            info["max_torque_rate"] = metrics["max_torque_rate"].measured
        else:
            info["max_torque_rate"] = torque_rate(log, period=period)
        return ScenarioResult(self.name, params, metrics, log, info)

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
