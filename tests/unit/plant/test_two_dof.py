"""The 2-DOF plant backend against an independent linear simulation and its physics limits.

The reference is the linear 2-DOF model of the core (suspension_core.linear_models,
`docs/method.md` Section 1) simulated by scipy; the backend integrates its own force law.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from quarter_car_sim.plant import PlantBackend, make_backend
from quarter_car_sim.roads import StepRoad
from suspension_core.linear_models import quarter_car
from suspension_core.vehicle import VehicleParameters

CAR = VehicleParameters()
WIDE = VehicleParameters(deflection_min_m=-1.0, deflection_max_m=1.0)   # end stops out of reach
DT = 1e-3


def linear_model(car: VehicleParameters, damping: float) -> signal.StateSpace:
    """x = [z_s, z_s', z_us, z_us'], inputs [z_r, u], outputs x."""
    model = quarter_car(car, damping)
    return signal.StateSpace(model.A, model.B, np.eye(4), np.zeros((4, 2)))


def run(backend: PlantBackend, steps: int, force=lambda k, s: 0.0):
    states = [backend.reset()]
    for k in range(steps):
        states.append(backend.step(force(k, states[-1])))
    return states


def test_satisfies_the_protocol_and_starts_at_static_equilibrium():
    backend = make_backend("two_dof", CAR, StepRoad(time_s=100.0))
    assert isinstance(backend, PlantBackend)
    assert (backend.travel_min_m, backend.travel_max_m) == (CAR.deflection_min_m, CAR.deflection_max_m)
    states = run(backend, 2000)
    for s in states:
        assert s.deflection_m == 0.0 and s.sprung_height_m == 0.0 and s.unsprung_height_m == 0.0
        assert s.sprung_accel_m_s2 == 0.0 and s.wheel_in_contact and not s.at_end_stop
    assert states[0].tire_force_n == pytest.approx((CAR.sprung_mass_kg + CAR.unsprung_mass_kg) * CAR.gravity_m_s2)
    assert states[-1].time_s == pytest.approx(2.0)


def test_starts_at_rest_on_the_roads_initial_height():
    s = make_backend("two_dof", CAR, StepRoad(initial_height_m=0.03)).reset()
    assert (s.sprung_height_m, s.unsprung_height_m, s.road_height_m, s.deflection_m) == (0.03, 0.03, 0.03, 0.0)


@pytest.mark.parametrize("damper", [True, False])
def test_step_response_matches_scipy_linear_simulation(damper):
    """The -4 cm reference step (linear tire), passive car and undamped active car (u = 0)."""
    t = np.arange(0, 8001) * DT
    road = StepRoad(time_s=2.0, height_m=-0.04)
    car = CAR if damper else WIDE  # undamped, the oscillation would reach the end stops
    states = run(make_backend("two_dof", car, road, passive_damper=damper, tire_lift_off=False), 8000)
    zr = np.array([road.height_m(tk) for tk in t])
    _, _, x = signal.lsim(linear_model(CAR, CAR.damping_n_s_m if damper else 0.0),
                          np.column_stack([zr, np.zeros_like(t)]), t, interp=False)  # exact for a ZOH step
    zs = np.array([s.sprung_height_m for s in states])
    zu = np.array([s.unsprung_height_m for s in states])
    rate = np.array([s.deflection_rate_m_s for s in states])
    # RK4's phase error grows over an undamped run: 1e-6 of the step over 6 s.
    tol = 1e-8 if damper else 4e-8
    assert np.max(np.abs(zs - x[:, 0])) < tol
    assert np.max(np.abs(zu - x[:, 2])) < tol
    assert np.max(np.abs(rate - (x[:, 1] - x[:, 3]))) < 100 * tol   # rates reach 1.4 m/s
    assert np.min(zs) < -0.045                           # it did overshoot: a real response was compared


def test_upward_step_keeps_contact_and_matches_scipy():
    """With the physical tire, a +4 cm step keeps contact: the same as the linear model."""
    t = np.arange(0, 3001) * DT
    road = StepRoad(time_s=0.5, height_m=0.04)
    states = run(make_backend("two_dof", CAR, road, passive_damper=True), 3000)
    assert all(s.wheel_in_contact for s in states)
    zr = np.array([road.height_m(tk) for tk in t])
    _, _, x = signal.lsim(linear_model(CAR, CAR.damping_n_s_m), np.column_stack([zr, np.zeros_like(t)]), t, interp=False)
    assert np.max(np.abs(np.array([s.sprung_height_m for s in states]) - x[:, 0])) < 1e-8


def test_actuator_force_sign_and_accel_match_scipy():
    """A 500 N force step pushes the chassis up and the wheel down, as the linear model says."""
    t = np.arange(0, 3001) * DT
    u = np.where(t >= 0.5, 500.0, 0.0)
    states = run(make_backend("two_dof", CAR, StepRoad(time_s=100.0)), 3000, force=lambda k, s: u[k])
    _, _, x = signal.lsim(linear_model(CAR, 0.0), np.column_stack([np.zeros_like(t), u]), t, interp=False)
    zs = np.array([s.sprung_height_m for s in states])
    assert np.max(np.abs(zs - x[:, 0])) < 1e-9
    # Undamped, it oscillates about the static offsets u / k (chassis up) (the wheel stays: the force is internal).
    assert np.mean(zs[1000:]) == pytest.approx(500.0 / CAR.spring_stiffness_n_m, rel=0.2)
    assert abs(np.mean([s.unsprung_height_m for s in states[1000:]])) < 2e-4   # the tire carries the same weight
    # Sprung acceleration at sample k+1 under the force held over [k, k+1].
    sys = linear_model(CAR, 0.0)
    for k in (600, 1500, 2999):
        xdot = sys.A @ x[k + 1] + sys.B @ np.array([0.0, u[k]])
        assert states[k + 1].sprung_accel_m_s2 == pytest.approx(xdot[1], abs=1e-6)


def test_large_drop_loses_contact_and_the_tire_never_pulls():
    road = StepRoad(time_s=0.5, height_m=-0.25)
    states = run(make_backend("two_dof", CAR, road, passive_damper=True), 2000)
    airborne = [s for s in states if not s.wheel_in_contact]
    assert len(airborne) > 20                               # tens of ms in the air
    assert all(s.tire_force_n == 0.0 for s in airborne)
    assert min(s.tire_force_n for s in states) >= 0.0
    # While airborne the wheel is above the road (the tire only pushes).
    assert all(s.unsprung_height_m - s.road_height_m > -1e-12 for s in airborne)
    assert states[-1].wheel_in_contact
    # Linear model would pull the wheel down with a negative tire force: a real difference.
    t = np.arange(0, 2001) * DT
    zr = np.array([road.height_m(tk) for tk in t])
    _, _, x = signal.lsim(linear_model(CAR, CAR.damping_n_s_m), np.column_stack([zr, np.zeros_like(t)]), t, interp=False)
    zu = np.array([s.unsprung_height_m for s in states])
    assert np.max(np.abs(zu - x[:, 2])) > 0.01


def test_end_stops_hold_the_travel_bounds():
    road = StepRoad(time_s=0.2, height_m=0.1)          # a 10 cm kerb: compresses past -9 cm
    states = run(make_backend("two_dof", CAR, road, passive_damper=True), 1500)
    deflection = np.array([s.deflection_m for s in states])
    assert deflection.min() < CAR.deflection_min_m           # reached the stop...
    assert deflection.min() > CAR.deflection_min_m - 0.01    # ...and the stop held it within 1 cm
    assert any(s.at_end_stop for s in states)
    free = run(make_backend("two_dof", WIDE, road, passive_damper=True), 1500)
    assert min(s.deflection_m for s in free) < CAR.deflection_min_m - 0.02   # without stops it goes further


def test_tables_small_signal_matches_linear_and_large_signal_stiffens():
    tables = pytest.importorskip("suspension_core.tables")
    from pathlib import Path

    path = Path(__file__).resolve().parents[3] / "config" / "vehicle" / "suspension_tables.yaml"
    tab = tables.load_suspension_tables(path)
    small = StepRoad(time_s=0.2, height_m=-0.002)
    lin = run(make_backend("two_dof", CAR, small, passive_damper=True), 1500)
    nl = run(make_backend("two_dof", CAR, small, passive_damper=True, tables=tab), 1500)
    assert max(abs(a.sprung_height_m - b.sprung_height_m) for a, b in zip(lin, nl)) < 2e-5   # 1 % of 2 mm
    big = StepRoad(time_s=0.2, height_m=0.075)         # linear spring: about -8.7 cm, well into the bump stop
    damping = lambda k, s: -CAR.damping_n_s_m * s.deflection_rate_m_s   # noqa: E731 (same damper for both)
    lin = run(make_backend("two_dof", CAR, big), 1000, force=damping)
    nl = run(make_backend("two_dof", CAR, big, tables=tab), 1000, force=damping)
    assert min(s.deflection_m for s in nl) > min(s.deflection_m for s in lin) + 0.002  # bump stop engaged


def test_bad_options_are_refused():
    with pytest.raises(ValueError, match="sample_time_s"):
        make_backend("two_dof", CAR, StepRoad(), sample_time_s=0.0)
    with pytest.raises(ValueError, match="substeps"):
        make_backend("two_dof", CAR, StepRoad(), substeps=0)
    with pytest.raises(TypeError):
        make_backend("two_dof", CAR, StepRoad(), no_such_option=1)
    with pytest.raises(ValueError, match="unknown plant backend"):
        make_backend("adams", CAR, StepRoad())
