"""Consistency of the MuJoCo multi-body car with the linear 2-DOF model (docs/plant-model.md).

The bounds are the differences the geometry explains (arms partly sprung: a lighter
effective wheel mass, so a higher, better-damped wheel hop), with some margin; a broken
calibration (contact stiffness, motion ratio, preload) falls well outside them.
"""
from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mujoco")

from quarter_car_sim.models.consistency import run_samples  # noqa: E402
from quarter_car_sim.models.modal import small_signal_modes, two_dof_linear_modes  # noqa: E402
from quarter_car_sim.models.mujoco_backend import MujocoBackend  # noqa: E402
from quarter_car_sim.models.two_dof import TwoDofBackend  # noqa: E402
from quarter_car_sim.roads import StepRoad  # noqa: E402
from suspension_core.vehicle import VehicleParameters  # noqa: E402

VEHICLE = VehicleParameters()


def _body_and_wheel(modes):
    body = [m for m in modes if 0.5 < m.frequency_hz < 4.0]
    wheel = [m for m in modes if 6.0 < m.frequency_hz < 30.0]
    assert len(body) == 1 and len(wheel) == 1, modes
    return body[0], wheel[0]


@pytest.mark.parametrize("passive_damper", [True, False])
def test_small_signal_modes_match_the_2dof_model(passive_damper: bool) -> None:
    backend = MujocoBackend(VEHICLE, StepRoad(), passive_damper=passive_damper)
    body, wheel = _body_and_wheel(small_signal_modes(backend))
    ref_body, ref_wheel = two_dof_linear_modes(VEHICLE, VEHICLE.damping_n_s_m if passive_damper else 0.0)
    assert body.frequency_hz == pytest.approx(ref_body.frequency_hz, rel=0.02)
    assert wheel.frequency_hz == pytest.approx(ref_wheel.frequency_hz, rel=0.10)
    assert wheel.frequency_hz > ref_wheel.frequency_hz  # lighter effective wheel mass
    if passive_damper:
        assert body.damping_ratio == pytest.approx(ref_body.damping_ratio, rel=0.05)
        assert wheel.damping_ratio == pytest.approx(ref_wheel.damping_ratio, rel=0.20)
    else:  # only the small tire and lateral slip damping are left
        assert 0.0 < body.damping_ratio < 0.01 and 0.0 < wheel.damping_ratio < 0.03


def test_static_deflections_under_gravity_match() -> None:
    backend = MujocoBackend(VEHICLE, StepRoad())
    backend.reset()
    g = VEHICLE.gravity_m_s2
    tire_static = (VEHICLE.sprung_mass_kg + VEHICLE.unsprung_mass_kg) * g / VEHICLE.tire_stiffness_n_m
    assert -float(backend.data.contact.dist[0]) == pytest.approx(tire_static, rel=1e-4)
    spring_static = VEHICLE.sprung_mass_kg * g / VEHICLE.spring_stiffness_n_m
    assert backend.static_wheel_preload_n / VEHICLE.spring_stiffness_n_m == pytest.approx(spring_static, rel=0.02)


def test_minus_4cm_step_matches_the_2dof_linear_response() -> None:
    road = StepRoad(time_s=0.2, height_m=-0.04)
    mj = run_samples(MujocoBackend(VEHICLE, road, passive_damper=True), 1700)
    ref = run_samples(TwoDofBackend(VEHICLE, road, passive_damper=True), 1700)
    assert mj[:, 0].min() == pytest.approx(ref[:, 0].min(), rel=0.02)       # peak chassis displacement
    assert mj[:, 2].min() == pytest.approx(ref[:, 2].min(), rel=0.05)       # peak compression
    assert mj[:, 2].max() == pytest.approx(ref[:, 2].max(), rel=0.05)       # peak rebound (wheel drop)
    assert np.abs(mj[:, 3]).max() == pytest.approx(np.abs(ref[:, 3]).max(), rel=0.10)  # peak acceleration
    assert np.abs(mj[:, 0] - ref[:, 0]).max() < 1.5e-3
    airborne_mj, airborne_ref = (mj[:, 5] < 0.5).sum(), (ref[:, 5] < 0.5).sum()
    assert airborne_ref > 0 and abs(int(airborne_mj) - int(airborne_ref)) <= 3
    assert mj[-1, 0] == pytest.approx(ref[-1, 0], abs=1e-3) and mj[-1, 0] < -0.035


class _FlatRoad:
    def height_m(self, time_s: float) -> float:
        return 0.0

    def velocity_m_s(self, time_s: float) -> float:
        return 0.0


def test_linearization_agrees_with_a_time_domain_identification() -> None:
    """The modes of small_signal_modes() are those of the simulated free response."""
    backend = MujocoBackend(VEHICLE, _FlatRoad(), passive_damper=True)
    linear = _body_and_wheel(small_signal_modes(backend))
    backend.reset()
    backend.step(200.0)  # a 1 ms force impulse, then the free response
    x = np.array([(s.sprung_height_m, s.unsprung_height_m) for s in (backend.step(0.0) for _ in range(3000))])
    # Every output of the free response obeys the same linear recurrence (order 6: the two
    # modes plus the slow lateral-slip and fast constraint poles); fit it by least squares.
    order = 6
    regressors = np.column_stack([np.concatenate([x[order - i - 1:len(x) - i - 1, j] for j in (0, 1)])
                                  for i in range(order)])
    target = np.concatenate([x[order:, j] for j in (0, 1)])
    coefficients = np.linalg.lstsq(regressors, target, rcond=None)[0]
    poles = np.log(np.roots(np.concatenate([[1.0], -coefficients])).astype(complex)) / backend.sample_time_s
    identified = sorted((abs(p) / (2 * np.pi), -p.real / abs(p)) for p in poles if p.imag > 1e-6)
    identified = [m for m in identified if m[0] < 100.0]
    assert len(identified) == 2
    for (frequency_hz, zeta), mode in zip(identified, linear):
        assert frequency_hz == pytest.approx(mode.frequency_hz, rel=0.005)
        assert zeta == pytest.approx(mode.damping_ratio, abs=0.005)
