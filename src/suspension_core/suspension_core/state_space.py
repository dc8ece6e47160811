"""The project's one state-space type: ``x' = A x + B u``, ``y = C x + D u`` (or its sampled form).

Plain numpy, no ROS.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class StateSpace:
    """A continuous-time state-space model ``x' = A x + B u``, ``y = C x + D u``."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray

    @classmethod
    def from_system(cls, system: "StateSpace") -> "StateSpace":
        """A copy of ``system`` (anything with A, B, C, D) with float arrays of its own."""
        return cls(*(np.array(m, dtype=float) for m in (system.A, system.B, system.C, system.D)))

    @property
    def n_states(self) -> int:
        return int(self.A.shape[0])

    def is_stable(self, margin: float = 0.0) -> bool:
        """True when every eigenvalue of A has real part below ``-margin``."""
        if self.n_states == 0:
            return True
        return bool(np.max(np.linalg.eigvals(self.A).real) < -margin)
