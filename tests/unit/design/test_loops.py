"""Closed loops with several controller inputs: continuous (feedthrough of z_s''), sampled, and the plant."""
from __future__ import annotations

import numpy as np
import pytest

from quarter_car_sim.models.two_dof import TwoDofBackend
from suspension_control.design.discretization_check import compare
from suspension_core.controller_file import load_vertex_controllers
from suspension_core.discretize import discretize, sampled_loop
from suspension_core.linear_models import (controller_loop, feedback_loop, measured_rows, quarter_car,
                                           static_gain_controller)
from suspension_core.state_space import StateSpace

BOTH = ("deflection_m", "sprung_accel_m_s2")
T = 1e-3


def test_measured_rows_map_the_input_names_to_the_car_outputs() -> None:
    assert measured_rows(BOTH) == [1, 2] and measured_rows(("sprung_accel_m_s2",)) == [2]
    with pytest.raises(ValueError, match="unknown controller input 'z_s'"):
        measured_rows(("z_s",))


def test_static_acceleration_feedback_solves_the_algebraic_loop(vehicle) -> None:
    """u = -g z_s'' with z_s'' = C_a x + u / m_s: u = -g C_a x / (1 + g / m_s), by hand."""
    car = quarter_car(vehicle, 1500.0)
    g = 50.0
    loop = feedback_loop(car, static_gain_controller([[-g]]), measured_rows(("sprung_accel_m_s2",)))
    gain = -g * car.C[2:3] / (1.0 + g / vehicle.sprung_mass_kg)
    np.testing.assert_allclose(loop.A, car.A + car.B[:, 1:] @ gain, rtol=1e-13, atol=1e-12)
    np.testing.assert_allclose(loop.C, car.C + car.D[:, 1:] @ gain, rtol=1e-13, atol=1e-12)
    with pytest.raises(ValueError, match="algebraic loop"):  # u = m_s z_s'' has no solution
        feedback_loop(car, static_gain_controller([[vehicle.sprung_mass_kg]]), [2])


def test_two_input_loop_equals_the_loop_assembled_by_hand(vehicle, acceleration_feedback) -> None:
    """u = -K_p z_def - c_sky v, v' = -v / tau + z_s'': the filter as a state of the loop."""
    kp, c_sky, tau, c0 = 5000.0, 2000.0, 1.0, 1500.0
    k = acceleration_feedback(static_gain_controller([[-kp]]), c_sky, tau)
    loop = controller_loop(vehicle, k, c0, BOTH)
    car = quarter_car(vehicle, c0)
    # u = F [x_p; v] with F = [-kp C_def, -c_sky] (no direct acceleration term, no algebraic loop).
    f = np.hstack([-kp * car.C[1:2], np.array([[-c_sky]])])
    a = np.block([[car.A, np.zeros((4, 1))], [car.C[2:3], np.array([[-1.0 / tau]])]])
    a = a + np.vstack([car.B[:, 1:], car.D[2:3, 1:]]) @ f
    np.testing.assert_allclose(loop.A, a, rtol=1e-13, atol=1e-9)
    assert loop.is_stable()


def simulate(loop, road_m: np.ndarray) -> np.ndarray:
    """Outputs of a discrete loop for the road samples ``road_m``."""
    x = np.zeros((loop.A.shape[0], 1))
    out = []
    for r in road_m:
        out.append((loop.C @ x + loop.D * r).ravel())
        x = loop.A @ x + loop.B * r
    return np.array(out)


class HeldStep:
    """A 1 cm road step at t = 10 ms: on the 2-DOF backend, held over each sample like the ZOH model."""

    def height_m(self, time_s: float) -> float:
        return 0.01 if time_s >= 0.01 - 1e-12 else 0.0

    def velocity_m_s(self, time_s: float) -> float:
        return 0.0


@pytest.mark.parametrize("inputs", [("deflection_m",), BOTH])
def test_sampled_loop_is_the_plant_backend_in_lockstep(vehicle, acceleration_feedback, inputs) -> None:
    """The 2-DOF backend with the discrete controller as the runtime applies it = sampled_loop.

    The backend gives, at sample k, the acceleration under the force applied over the
    previous sample; the sampled loop models exactly that. (Modelled with the force of
    sample k instead, the loop differs from the backend by about 3e-3 here.) c0 = 0 and a
    linear tire: the controller is the whole force, and the plant is the linear car.
    """
    k = static_gain_controller([[-5000.0]])
    if len(inputs) == 2:
        k = acceleration_feedback(k, 2000.0)
    kd = discretize(k, T, "tustin")
    backend = TwoDofBackend(vehicle, HeldStep(), sample_time_s=T, tire_lift_off=False)
    state = backend.reset()
    x = np.zeros((kd.A.shape[0], 1))
    measured = []
    for _ in range(800):
        signals = {"deflection_m": state.deflection_m, "sprung_accel_m_s2": state.sprung_accel_m_s2}
        y = np.array([[signals[name]] for name in inputs])
        u = float((kd.C @ x + kd.D @ y)[0, 0])
        x = kd.A @ x + kd.B @ y
        measured.append((state.sprung_height_m, state.deflection_m, state.unsprung_height_m))
        state = backend.step(u)
    measured = np.array(measured)
    road = np.where(np.arange(800) >= 10, 0.01, 0.0)
    model = simulate(sampled_loop(quarter_car(vehicle, 0.0), kd, T, measured_rows(inputs)), road)[:, [0, 1, 3]]
    scale = np.max(np.abs(measured), axis=0)
    assert np.max(np.abs(model - measured) / scale) < 1e-6
    assert np.ptp(measured[:, 1]) > 1e-3  # a real response


def test_sampled_and_continuous_loops_agree_for_two_inputs_as_for_one(acceleration_feedback,
                                                                      write_controller_file, tmp_path) -> None:
    """discretization_check.compare on u = -K_p z_def (1 input) and u = -K_p z_def - c_sky v (2 inputs).

    K_p rolled off at 30 Hz (a file needs a state: a static controller's empty B is not written).
    """
    w = 2 * np.pi * 30.0
    deflection = StateSpace(np.array([[-w]]), np.array([[w]]), np.array([[-5000.0]]), np.zeros((1, 1)))
    one = load_vertex_controllers(write_controller_file(tmp_path / "one.yaml", deflection))
    two = load_vertex_controllers(write_controller_file(tmp_path / "two.yaml",
                                                        acceleration_feedback(deflection, 2000.0), BOTH))
    assert two.inputs == BOTH and two.vertices[0].discrete.D[0, 1] != 0.0
    results = {n: compare(k, np.array([0.0])) for n, k in (("one", one), ("two", two))}
    for result in results.values():
        assert result["max_spectral_radius"]["blend_discrete"] < 1.0
        assert result["max_rel_response_change"]["blend_discrete"] < 0.01
        assert max(result["max_term_change"]["blend_discrete"].values()) < 0.005
    # The acceleration input costs no more than a few times the one-input discretization error.
    assert results["two"]["max_rel_response_change"]["blend_discrete"] < 5 * max(
        results["one"]["max_rel_response_change"]["blend_discrete"], 1e-3)
