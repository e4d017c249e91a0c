"""Centroidal momentum task (angular, linear or both).

The centroidal momentum ``h_G = A_G v = [m ċ; k_G]`` (linear momentum; angular momentum about
the centre of mass, world axes) changes as ``ḣ_G = A_G q̈ + Ȧ_G v``. The task damps it
towards a reference (zero by default)::

    A_G q̈ = ḣ_r + K_D (h_r − h_G) − Ȧ_G v

on the selected components (``"angular"`` by default: the usual "keep the angular momentum
small" regulariser of balance controllers; ``"linear"``; ``"both"``). ``error = h_r − h_G``
(N·s, N·m·s).
"""

from __future__ import annotations

import numpy as np

from .base import Task, check_gain, check_vector

__all__ = ["MomentumTask"]

_ROWS = {"linear": slice(0, 3), "angular": slice(3, 6), "both": slice(0, 6)}


class MomentumTask(Task):
    """Regulate centroidal momentum: ``ḣ = ḣ_r + K_D (h_r − h)`` on ``components``."""

    def __init__(self, *, kd=10.0, weight: float = 1e-2, hard: bool = False, components: str = "angular",
                 name: str = "momentum") -> None:
        super().__init__(name, weight, hard)
        if components not in _ROWS:
            raise ValueError(f"{name}: components must be one of {sorted(_ROWS)}, got {components!r}")
        self.rows = _ROWS[components]
        self.dim = self.rows.stop - self.rows.start
        self.kd = check_gain(f"{name} kd", kd, self.dim)
        self.h_ref = np.zeros(self.dim)
        self.dh_ref = np.zeros(self.dim)
        self.error = np.zeros(self.dim)

    def set_reference(self, h, dh=None) -> None:
        """Momentum reference (``dim``) and its rate (default zero)."""
        self.h_ref = check_vector(f"{self.name} reference", h, self.dim)
        self.dh_ref = np.zeros(self.dim) if dh is None else check_vector(f"{self.name} reference rate", dh, self.dim)
        if self._core is not None:
            self._core.push(self)

    def bind(self, robot, dt: float) -> None:
        self.robot = robot

    def compute(self, rd) -> None:
        r = self.rows
        e = self.h_ref - rd.centroidal_momentum()[r]
        self.error = e
        self.A_qdd = rd.centroidal_matrix()[r]
        self.b = self.dh_ref + self.kd * e - rd.centroidal_drift()[r]
