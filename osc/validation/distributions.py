"""The value of a swept parameter: ``uniform(a,b)``, ``normal(m,s)``, ``choice(a,b,…)``, ``grid(a,b,n)`` or a
plain value, as ``osc sweep --set KEY=DIST`` reads it (:func:`parse`), drawn per sample against the
parameter's declared type and range (:meth:`Distribution.draw`).

* ``uniform(a,b)``: uniform on ``[a, b]``; for an integer parameter, the integers ``a … b`` equally likely.
* ``normal(m,s)``: Gaussian of mean ``m`` and σ ``s`` (float parameters only; a draw outside the
  parameter's range is an error, not clipped).
* ``choice(a,b,…)``: one of the values, equally likely (any type: ``choice(proxsuite,osqp)``).
* ``grid(a,b,n)``: the ``n`` evenly spaced values from ``a`` to ``b``; the sweep runs its samples at every
  point of its grids' product.
* anything else: a plain value, the same in every sample (checked as ``osc validate --set`` checks it).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["FORMS", "Distribution", "parse"]

#: the accepted forms, for error messages
FORMS = "uniform(a,b), normal(m,s), choice(a,b,...), grid(a,b,n) or a plain value"

_CALL = re.compile(r"^\s*([A-Za-z_]\w*)\s*\((.*)\)\s*$", re.DOTALL)
_EXPECTED = {
    "uniform": "uniform(a,b): two numbers a <= b, e.g. uniform(0.5,1.5)",
    "normal": "normal(m,s): a mean and a standard deviation s >= 0, e.g. normal(0,0.1)",
    "choice": "choice(a,b,...): one or more comma-separated values, e.g. choice(0,1,2)",
    "grid": "grid(a,b,n): two numbers and a whole number of points n >= 1, e.g. grid(0.5,2,4)",
}


@dataclass(frozen=True)
class Distribution:
    """A parsed ``--set`` value of ``osc sweep``.

    Args:
        kind: ``"uniform"``, ``"normal"``, ``"choice"``, ``"grid"`` or ``"value"`` (a plain value).
        args: the numbers of ``uniform`` / ``normal`` / ``grid`` (``grid``'s ``n`` as a float), or the value
            texts of ``choice`` / ``value``.
        text: what was typed.
    """

    kind: str
    args: tuple
    text: str

    @property
    def random(self) -> bool:
        """Whether each sample draws its own value (``uniform``, ``normal``, ``choice``)."""
        return self.kind in ("uniform", "normal", "choice")

    def grid_values(self) -> list[float]:
        """The ``n`` values of a ``grid(a,b,n)`` (``[a]`` when ``n`` is 1)."""
        a, b, n = self.args
        return [float(x) for x in np.linspace(a, b, int(n))]

    def check(self, name: str, param) -> None:
        """Check that every value the distribution can give suits ``param`` (its type and range): the ends of
        ``uniform`` and the points of ``grid``, every ``choice``, the plain value.

        Args:
            name: the parameter's name (for messages).
            param: its :class:`~osc.validation.scenarios.base.Param`.

        Raises:
            ValueError: naming the parameter, the distribution and what the parameter accepts.
        """
        kind = type(param.default)
        numeric = kind in (int, float) and param.allowed() is None
        if self.kind in ("uniform", "normal", "grid") and not numeric:
            raise ValueError(f"{name}={self.text}: parameter {name!r} takes {param.accepted()} "
                             f"({kind.__name__}); use choice(...) or a plain value")
        if self.kind == "normal" and kind is int:
            raise ValueError(f"{name}={self.text}: parameter {name!r} is an integer; use uniform(a,b) (integers a "
                             f"to b) or choice(...)")
        try:
            if self.kind == "uniform":
                for x in self.args[:2]:
                    param.check(name, x)
            elif self.kind == "grid":
                for x in self.grid_values():
                    param.check(name, x)
            elif self.kind in ("choice", "value"):
                for text in self.args:
                    param.parse(name, text)
        except ValueError as exc:
            raise ValueError(f"{name}={self.text}: {exc}") from None

    def draw(self, name: str, param, rng: np.random.Generator, grid_value: float | None = None) -> Any:
        """One sample's value, of ``param``'s type and checked against its range.

        Args:
            name: the parameter's name (for messages).
            param: its :class:`~osc.validation.scenarios.base.Param`.
            rng: the sweep's generator (``uniform``, ``normal``, ``choice`` draw from it).
            grid_value: the grid point of this sample (``grid`` only).

        Returns:
            The value (an int for an integer parameter, a float for a float one, the parsed value of a plain
            value or a choice).

        Raises:
            ValueError: a ``normal`` draw outside the parameter's range.
        """
        if self.kind == "uniform":
            a, b = self.args
            if type(param.default) is int:
                return int(rng.integers(int(a), int(b), endpoint=True))
            return param.check(name, float(rng.uniform(a, b)))
        if self.kind == "normal":
            x = float(rng.normal(*self.args))
            try:
                return param.check(name, x)
            except ValueError as exc:
                raise ValueError(f"{name}={self.text} drew {x!r}, outside what {name!r} accepts ({exc}); use a "
                                 f"smaller σ or uniform(a,b)") from None
        if self.kind == "choice":
            return param.parse(name, self.args[int(rng.integers(len(self.args)))])
        if self.kind == "grid":
            return param.check(name, grid_value)
        return param.parse(name, self.args[0])


def _numbers(kind: str, body: str, text: str, count: int) -> tuple[float, ...]:
    parts = [x.strip() for x in body.split(",")]
    try:
        if len(parts) != count:
            raise ValueError
        values = tuple(float(x) for x in parts)
    except ValueError:
        raise ValueError(f"{text!r}: expected {_EXPECTED[kind]}") from None
    if not all(math.isfinite(x) for x in values):
        raise ValueError(f"{text!r}: expected finite numbers, {_EXPECTED[kind]}")
    return values


def parse(text: str) -> Distribution:
    """Parse one ``--set`` value of ``osc sweep``.

    Args:
        text: ``uniform(a,b)``, ``normal(m,s)``, ``choice(a,b,…)``, ``grid(a,b,n)`` or a plain value.

    Returns:
        The :class:`Distribution`.

    Raises:
        ValueError: a malformed form, naming the text and the expected form (``'uniform(1)': expected
            uniform(a,b): two numbers a <= b, …``), or an unknown function name.
    """
    m = _CALL.match(text)
    if m is None:
        if not text.strip():
            raise ValueError(f"empty value; expected {FORMS}")
        return Distribution("value", (text.strip(),), text)
    kind, body = m.group(1).lower(), m.group(2)
    if kind not in _EXPECTED:
        raise ValueError(f"{text!r}: unknown distribution {m.group(1)!r}; expected {FORMS}")
    if kind == "choice":
        items = tuple(x.strip() for x in body.split(","))
        if not all(items):
            raise ValueError(f"{text!r}: expected {_EXPECTED[kind]}")
        return Distribution(kind, items, text)
    if kind == "grid":
        a, b, n = _numbers(kind, body, text, 3)
        if not (n >= 1 and float(n).is_integer()):
            raise ValueError(f"{text!r}: the number of points must be a whole number >= 1, got {n:g}; "
                             f"expected {_EXPECTED[kind]}")
        return Distribution(kind, (a, b, n), text)
    a, b = _numbers(kind, body, text, 2)
    if kind == "uniform" and not a <= b:
        raise ValueError(f"{text!r}: a > b; expected {_EXPECTED[kind]}")
    if kind == "normal" and not b >= 0:
        raise ValueError(f"{text!r}: σ < 0; expected {_EXPECTED[kind]}")
    return Distribution(kind, (a, b), text)
