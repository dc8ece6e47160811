"""Vertex-controller sets built in the tests (no synthesis needed): small, known controllers."""
from __future__ import annotations

from typing import Callable, Sequence

import numpy as np
import pytest

from suspension_control.design.controller_file import (ControllerVertex, StateSpaceMatrices,
                                                       VertexControllerSet)
from suspension_control.design.discretize import discretize
from suspension_control.design.models import StateSpace


def lowpass_controller(gain_n_m: float, corner_hz: float, direct_n_m: float, order: int) -> StateSpace:
    """u_hinf = -(direct + gain / (s / w + 1)^order) z_def: a chain of first-order low passes."""
    w = 2.0 * np.pi * corner_hz
    a = -w * np.eye(order) + w * np.eye(order, k=-1)
    b = np.zeros((order, 1))
    b[0, 0] = w
    c = np.zeros((1, order))
    c[0, -1] = -gain_n_m
    return StateSpace(a, b, c, np.array([[-direct_n_m]]))


def make_vertex_set(gains_n_m: Sequence[float], *, direct_n_m: float = 500.0, order: int = 6,
                    bounds: Sequence[float] = (0.1, 0.9), corner_hz: float = 5.0,
                    sample_time_s: float = 1e-3, c0_n_s_per_m: float = 1500.0) -> VertexControllerSet:
    """One vertex per gain (1 gain: LTI, no parameter; 2 gains: LPV over rho1 in ``bounds``)."""
    lpv = len(gains_n_m) == 2
    vertices = []
    for index, gain in enumerate(gains_n_m):
        continuous = lowpass_controller(gain, corner_hz, direct_n_m * (1 + index), order)
        discrete = discretize(continuous, sample_time_s, "tustin")
        coords = np.array([bounds[index]]) if lpv else np.zeros(0)
        vertices.append(ControllerVertex(coords, StateSpaceMatrices.from_state_space(continuous),
                                         StateSpaceMatrices.from_state_space(discrete)))
    return VertexControllerSet(
        name="test_lpv" if lpv else "test_lti",
        parameter_names=("rho1",) if lpv else (),
        bounds=np.array([list(bounds)]) if lpv else np.zeros((0, 2)),
        vertices=tuple(vertices), sample_time_s=sample_time_s, discretization="tustin",
        c0_n_s_per_m=c0_n_s_per_m, gamma=1.0, design_hash="sha256:test", metadata={})


@pytest.fixture
def vertex_set_factory() -> Callable[..., VertexControllerSet]:
    return make_vertex_set
