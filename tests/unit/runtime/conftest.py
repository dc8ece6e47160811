"""Vertex-controller sets built in the tests (no synthesis needed): small, known controllers."""
from __future__ import annotations

import functools
from pathlib import Path
from typing import Callable, Sequence

import pytest

from suspension_core.controller_file import VertexControllerSet


def make_vertex_set(gains_n_m: Sequence[float], *, build: Callable, augment: Callable, lowpass: Callable,
                    direct_n_m: float = 500.0,
                    order: int = 6, bounds: Sequence[float] = (0.1, 0.9), corner_hz: float = 5.0,
                    sample_time_s: float = 1e-3, c0_n_s_per_m: float = 1500.0,
                    sky_n_s_per_m: Sequence[float] = ()) -> VertexControllerSet:
    """One vertex per gain (1 gain: LTI, no parameter; 2 gains: LPV over rho1 in ``bounds``).

    With ``sky_n_s_per_m`` (one per vertex) the vertices take the inputs
    ``[deflection_m, sprung_accel_m_s2]``: ``augment(controller, c_sky)`` adds the
    leaky-integrated acceleration (the ``acceleration_feedback`` fixture). ``build`` is the
    ``controller_set_factory`` fixture, ``lowpass`` the ``lowpass_controller`` one.
    """
    controllers = [lowpass(gain, corner_hz, direct_n_m * (1 + index), order)
                   for index, gain in enumerate(gains_n_m)]
    inputs = ("deflection_m",)
    if sky_n_s_per_m:
        controllers = [augment(k, c_sky) for k, c_sky in zip(controllers, sky_n_s_per_m)]
        inputs = ("deflection_m", "sprung_accel_m_s2")
    return build(controllers, inputs, c0_n_s_per_m=c0_n_s_per_m, sample_time_s=sample_time_s, bounds=tuple(bounds))


@pytest.fixture
def vertex_set_factory(acceleration_feedback, controller_set_factory,
                       lowpass_controller) -> Callable[..., VertexControllerSet]:
    return functools.partial(make_vertex_set, build=controller_set_factory, augment=acceleration_feedback,
                             lowpass=lowpass_controller)


@pytest.fixture
def alias_bomb(tmp_path: Path) -> Path:
    """A 342-byte "billion laughs" YAML file: 9 levels of 9 aliases, 9**9 strings once expanded."""
    text = 'a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]\n'
    previous = "a"
    for name in "bcdefghi":
        text += f"{name}: &{name} [" + ",".join([f"*{previous}"] * 9) + "]\n"
        previous = name
    path = Path(tmp_path) / "bomb.yaml"
    path.write_text(text)
    return path
