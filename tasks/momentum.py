"""Centroidal momentum task (angular, linear or both).

The centroidal momentum ``h_G = A_G v = [m ċ; k_G]`` (linear momentum; angular momentum about
the centre of mass, world axes) changes as ``ḣ_G = A_G q̈ + Ȧ_G v``. The task damps it
towards a reference (zero by default)::

    A_G q̈ = ḣ_r + K_D (h_r − h_G) − Ȧ_G v

on the selected components (``"angular"`` by default: the usual "keep the angular momentum
small" regulariser of balance controllers; ``"linear"``; ``"both"``). ``error = h_r − h_G``
(N·s, N·m·s). The rows are computed by the compiled core (``src/qposc_core/tasks/momentum.cpp``).
"""

from __future__ import annotations

import numpy as np

from osc import _core

from .base import (
    Compiled,
    Task,
    check_gain,
    check_vector,
    construction_only,
    given,
    optional_vector,
)

__all__ = ["MomentumTask"]

_ROWS = {"linear": (0, 3), "angular": (3, 3), "both": (0, 6)}


class MomentumTask(Compiled, Task):
    """Regulate centroidal momentum: ``ḣ = ḣ_r + K_D (h_r − h)`` on ``components``.

    The reference ``h_r`` is zero until :meth:`set_reference` gives one.

    Args:
        kd: damping ``K_D`` [1/s], finite and ≥ 0: a scalar or one per row (3 for ``"linear"`` or
            ``"angular"``, 6 for ``"both"``: ``[linear; angular]``, world axes).
        weight: cost weight, finite and > 0 (ignored when hard); small by default, a regulariser.
        hard: an equality constraint instead of a cost.
        priority: 0 = hard constraint, 1, 2, … = strict levels solved lexicographically (default 1).
        components: the rows kept: ``"angular"`` (default; the angular momentum about the CoM [N·m·s]),
            ``"linear"`` (``m ċ`` [N·s]) or ``"both"``.
        name: the task's name, used in status and errors.

    Raises:
        TypeError: when ``components`` or ``name`` is not a str, ``kd`` or the weight is not made of real
            numbers, or ``hard`` is not a bool.
        ValueError: when ``components`` is not one of ``"angular"``, ``"linear"``, ``"both"``, ``name`` is
            empty, ``kd`` is negative, not finite or of the wrong size, the weight is not finite and > 0, or
            the priority is not an int ≥ 0 (or contradicts ``hard``).
    """

    def __init__(self, *, kd: float | np.ndarray = 10.0, weight: float = 1e-2, hard: bool = False, priority: int = 1,
                 components: str = "angular",
                 name: str = "momentum") -> None:
        if not isinstance(components, str):
            raise TypeError(f"{name}: components must be one of {sorted(_ROWS)}, got {given(components)}")
        if components not in _ROWS:
            raise ValueError(f"{name}: components must be one of {sorted(_ROWS)}, got {components!r}")
        super().__init__(name, weight, hard, priority=priority, _impl=_core.MomentumTask(*_ROWS[components]))
        self._components = components
        self.kd = kd

    components = construction_only("components", "``\"linear\"``, ``\"angular\"`` or ``\"both\"``.")

    @property
    def kd(self) -> np.ndarray:
        """Damping ``K_D`` [1/s] per row (takes effect at the next tick)."""
        return self._impl.kd

    @kd.setter
    def kd(self, value) -> None:
        self._impl.kd = check_gain(f"{self.name} kd", value, self._impl.dim)

    h_ref = property(lambda self: self._impl.h_ref, doc="Momentum reference (``dim``).")
    dh_ref = property(lambda self: self._impl.dh_ref, doc="Momentum rate reference (``dim``).")

    def set_reference(self, h, dh=None) -> None:
        """Momentum reference (``dim``) and its rate (default zero)."""
        n = self._impl.dim
        h = check_vector(f"{self.name} reference", h, n)
        dh = optional_vector(f"{self.name} reference rate", dh, n)
        self._impl.h_ref, self._impl.dh_ref = h, dh  # both checked first: a refused value changes nothing

    def bind(self, robot, dt: float) -> None:
        self._bind_sizes(robot)
