"""The blended discrete controller: blend = vertex at a vertex, saturation conditioning."""
import numpy as np
import pytest

from suspension_control.runtime.blended_controller import BlendedController, conditioning_check
from suspension_control.runtime.scheduling import DeflectionScheduler, ScheduleSettings
from suspension_control.runtime.strategies import HinfStrategy
from suspension_core.polytope import polytope_weights


def reference_response(matrices, inputs):
    """x[k+1] = A x + B y, u = C x + D y with numpy matrices (the textbook form).

    ``inputs``: y[k] per sample, shape (n,) for one input or (n, m).
    """
    x = np.zeros((matrices.A.shape[0], 1))
    out = []
    for y in inputs:
        y = np.reshape(y, (-1, 1))
        out.append(float((matrices.C @ x + matrices.D @ y)[0, 0]))
        x = matrices.A @ x + matrices.B @ y
    return np.array(out)


def road_like_inputs(n: int = 400) -> np.ndarray:
    t = np.arange(n) * 1e-3
    return 0.02 * np.sin(2 * np.pi * 3 * t) + 0.01 * np.sign(np.sin(2 * np.pi * 11 * t))


def measurements_for(names, n: int = 400) -> np.ndarray:
    """y[k] for the inputs ``names``: a road-like deflection [m] and a chassis acceleration [m/s^2].

    Shape (n,) for one input (the form the controller takes), (n, m) otherwise.
    """
    t = np.arange(n) * 1e-3
    signals = {"deflection_m": road_like_inputs(n), "sprung_accel_m_s2": 3.0 * np.cos(2 * np.pi * 1.5 * t)}
    columns = np.column_stack([signals[name] for name in names])
    return columns[:, 0] if len(names) == 1 else columns


def as_measurement(y):
    """One sample of :func:`measurements_for` as the controller takes it (float, or tuple of floats)."""
    return float(y) if np.ndim(y) == 0 else tuple(float(v) for v in y)


@pytest.mark.parametrize("vertex", [0, 1])
def test_lpv_blend_frozen_at_a_vertex_equals_that_vertex_lti_controller(vertex_set_factory, vertex: int) -> None:
    vertex_set = vertex_set_factory([20000.0, 5000.0])
    rho = float(vertex_set.bounds[0, vertex])
    settings = ScheduleSettings(rho_min=0.1, rho_max=0.9, comfort_fraction=0.3, limit_fraction=0.7)
    strategy = HinfStrategy(vertex_set, DeflectionScheduler(settings, 1e-3), anti_windup="none",
                            divergence_force_n=1e9)
    inputs = road_like_inputs()
    alpha = polytope_weights(np.array([rho]), vertex_set.bounds)
    controller = BlendedController(vertex_set, anti_windup="none")
    blended = []
    for y in inputs:
        blended.append(controller.output(alpha, y))
        controller.commit(blended[-1], blended[-1])
    expected = reference_response(vertex_set.vertices[vertex].discrete, inputs)
    np.testing.assert_allclose(blended, expected, rtol=1e-12, atol=1e-9)
    assert np.ptp(expected) > 50.0  # a real response, not zeros
    # The strategy's own alpha (affine form of the polytope formula) agrees with the design's.
    for r in np.linspace(0.1, 0.9, 17):
        np.testing.assert_allclose(strategy.alpha_of(r), polytope_weights(np.array([r]), vertex_set.bounds),
                                   atol=1e-15)


def test_blend_is_the_alpha_combination_of_the_vertex_matrices(vertex_set_factory) -> None:
    vertex_set = vertex_set_factory([20000.0, 5000.0])
    alpha = np.array([0.25, 0.75])
    mats = [v.discrete for v in vertex_set.vertices]
    from types import SimpleNamespace
    blend = SimpleNamespace(**{m: sum(a * getattr(v, m) for a, v in zip(alpha, mats)) for m in "ABCD"})
    controller = BlendedController(vertex_set, anti_windup="none")
    inputs = road_like_inputs()
    got = []
    for y in inputs:
        got.append(controller.output(alpha, y))
        controller.commit(got[-1], got[-1])
    np.testing.assert_allclose(got, reference_response(blend, inputs), rtol=1e-12, atol=1e-9)


def test_lti_strategy_matches_the_single_vertex(vertex_set_factory) -> None:
    vertex_set = vertex_set_factory([20000.0])
    strategy = HinfStrategy(vertex_set, None, anti_windup="none", divergence_force_n=1e9)
    inputs = road_like_inputs()
    forces = []
    for y in inputs:
        forces.append(strategy.compute(y, 0.1, 0.0))
        strategy.commit(forces[-1])
    expected = reference_response(vertex_set.vertices[0].discrete, inputs) - 1500.0 * 0.1
    np.testing.assert_allclose(forces, expected, rtol=1e-12, atol=1e-9)
    assert strategy.alpha == [1.0] and np.isnan(strategy.rho)


def test_conditioned_state_reproduces_the_applied_output(vertex_set_factory) -> None:
    """After a clipped sample the state is the one the realizable input y_r would give."""
    vertex_set = vertex_set_factory([300.0])  # minimum phase: gain below the direct term
    assert conditioning_check(vertex_set) == ""
    d = vertex_set.vertices[0].discrete
    controller = BlendedController(vertex_set, anti_windup="conditioned")
    alpha = np.ones(1)
    for y in road_like_inputs(50):
        u = controller.output(alpha, y)
        controller.commit(u, u)
    x = controller.state.reshape(-1, 1)
    y = 0.05
    u = controller.output(alpha, y)
    applied = u * 0.3
    controller.commit(applied, u)
    y_r = (applied - float((d.C @ x)[0, 0])) / float(d.D[0, 0])
    np.testing.assert_allclose(controller.state, (d.A @ x + d.B * y_r).ravel(), rtol=1e-10, atol=1e-12)
    # Unconditioned: the state follows the true measurement.
    plain = BlendedController(vertex_set, anti_windup="none")
    plain.set_state(x.ravel())
    u2 = plain.output(alpha, y)
    plain.commit(applied, u2)
    np.testing.assert_allclose(plain.state, (d.A @ x + d.B * y).ravel(), rtol=1e-12)


def test_conditioning_check_refuses_unsuitable_controllers(vertex_set_factory) -> None:
    assert "strictly proper" in conditioning_check(vertex_set_factory([20000.0], direct_n_m=0.0))
    # Zeros of 500 (s/w + 1)^6 + 20000 are in the right half plane: conditioning would be unstable.
    assert "unstable" in conditioning_check(vertex_set_factory([20000.0]))


def test_non_finite_state_is_reported(vertex_set_factory) -> None:
    controller = BlendedController(vertex_set_factory([20000.0]), anti_windup="none")
    controller.set_state([np.nan] * controller.order)
    u = controller.output(np.ones(1), 0.01)
    assert np.isnan(u) and controller.commit(u, u) is False
    controller.reset()
    assert np.all(controller.state == 0.0)


def saturated_mismatch(vertex_set, mode: str, limit_n: float, samples: int = 400,
                       step=None, initial_state=None) -> tuple[list, list]:
    """Run a controller on a step of its inputs with its force clipped; return requested and applied u_hinf.

    ``step``: y of the step, one value per input (default: 4 cm of deflection, 0 for any other input);
    ``initial_state``: x[0] (default 0).
    """
    from suspension_control.runtime.blended_controller import choose_anti_windup
    used, gains, _ = choose_anti_windup(vertex_set, mode)
    controller = BlendedController(vertex_set, used, gains)
    if initial_state is not None:
        controller.set_state(initial_state)
    alpha = np.full(len(vertex_set.vertices), 1.0 / len(vertex_set.vertices))
    if step is None:
        step = [0.04 if name == "deflection_m" else 0.0 for name in controller.inputs]
    step = as_measurement(step)
    requested, applied = [], []
    for _ in range(samples):
        u = controller.output(alpha, step)
        clipped = float(np.clip(u, -limit_n, limit_n))
        controller.commit(clipped, u)
        requested.append(u)
        applied.append(clipped)
    return requested, applied


def test_observer_anti_windup_on_the_shipped_lpv_controllers_keeps_the_state_consistent() -> None:
    """The observer form on the design's own LPV file: auto's choice, and the steady-state mismatch it leaves."""
    from pathlib import Path

    from suspension_control.runtime.blended_controller import choose_anti_windup
    from suspension_core.controller_file import load_vertex_controllers
    vertex_set = load_vertex_controllers(Path(__file__).resolve().parents[3] / "config/controllers/lpv.yaml")
    hanus_reason = conditioning_check(vertex_set)
    mode, _, note = choose_anti_windup(vertex_set, "auto")
    assert mode == ("observer" if hanus_reason else "conditioned")
    if hanus_reason:  # the shipped designs so far: non-minimum phase
        assert "Hanus not applicable" in note
        with pytest.raises(ValueError, match="conditioned"):
            choose_anti_windup(vertex_set, "conditioned")
    _, gains, _ = choose_anti_windup(vertex_set, "observer")
    # The blended controller at alpha = [0.5, 0.5] (the runs below). A step of the inputs
    # along its DC gain asks for 1 kN at steady state, whatever the inputs and the design,
    # clipped to 300 N. The shipped controllers have poles up to |z| = 0.9999 (settling
    # in about 1e5 samples), so each run starts at the steady state that the correction
    # x[k+1] = A x + B y + L (u_applied - u_requested) predicts and checks that the runtime
    # stays there: the steady state of its update is that one.
    mats = {m: sum(0.5 * np.asarray(getattr(v.discrete, m)) for v in vertex_set.vertices) for m in "ABCD"}
    gain = (0.5 * gains[0] + 0.5 * gains[1]).reshape(-1, 1)
    eye = np.eye(len(gain))
    dc = (mats["C"] @ np.linalg.solve(eye - mats["A"], mats["B"]) + mats["D"]).ravel()
    step = (1000.0 * dc / float(dc @ dc)).reshape(-1, 1)
    x_none = np.linalg.solve(eye - mats["A"], mats["B"] @ step)
    x_obs = np.linalg.solve(eye - mats["A"] + gain @ mats["C"], mats["B"] @ step + gain * (300.0 - mats["D"] @ step))
    requested_none, applied = saturated_mismatch(vertex_set, "none", 300.0, 500, step.ravel(), x_none.ravel())
    requested_obs, applied_obs = saturated_mismatch(vertex_set, "observer", 300.0, 500, step.ravel(), x_obs.ravel())
    assert requested_none[0] == pytest.approx(1000.0, rel=1e-6)  # the bound is really hit, and stays hit
    assert requested_none[-1] == pytest.approx(requested_none[0], rel=1e-9)
    assert requested_obs[-1] == pytest.approx(requested_obs[0], rel=1e-9) and requested_obs[0] > 300.0
    mismatch_none = requested_none[-1] - applied[-1]
    mismatch_obs = requested_obs[-1] - applied_obs[-1]
    # Steady state under a clipped force: the correction divides the mismatch by
    # 1 + C (I - A)^-1 L of the blended controller.
    factor = 1.0 + float((mats["C"] @ np.linalg.solve(eye - mats["A"], gain))[0, 0])
    assert factor > 1.0
    assert mismatch_obs == pytest.approx(mismatch_none / factor, rel=1e-6)
    # Unsaturated, the three modes are the same controller.
    assert saturated_mismatch(vertex_set, "observer", 1e9)[0] == pytest.approx(
        saturated_mismatch(vertex_set, "none", 1e9)[0], rel=1e-12)


@pytest.mark.parametrize("vertex", [0, 1])
def test_shipped_lpv_blend_at_a_vertex_equals_that_vertex_controller(vertex: int) -> None:
    """The design's own LPV file: alpha of a vertex reproduces that vertex's discrete controller."""
    from pathlib import Path

    from suspension_core.controller_file import load_vertex_controllers
    vertex_set = load_vertex_controllers(Path(__file__).resolve().parents[3] / "config/controllers/lpv.yaml")
    alpha = polytope_weights(np.array([vertex_set.bounds[0, vertex]]), vertex_set.bounds)
    controller = BlendedController(vertex_set, "none")
    inputs = measurements_for(vertex_set.inputs)
    got = []
    for y in inputs:
        got.append(controller.output(alpha, as_measurement(y)))
        controller.commit(got[-1], got[-1])
    expected = reference_response(vertex_set.vertices[vertex].discrete, inputs)
    np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-9 * np.abs(expected).max())
    assert np.abs(expected).max() > 10.0


def test_strategy_update_uses_the_polytope_weights_of_its_rho(vertex_set_factory) -> None:
    """compute() builds alpha from scalars (fast path): it must equal the design's weights at rho."""
    vertex_set = vertex_set_factory([20000.0, 5000.0])
    settings = ScheduleSettings(rho_min=0.1, rho_max=0.9, comfort_fraction=0.3, limit_fraction=0.7)
    strategy = HinfStrategy(vertex_set, DeflectionScheduler(settings, 1e-3), anti_windup="none",
                            divergence_force_n=1e9)
    reference = BlendedController(vertex_set, anti_windup="none")
    rhos = []
    for deflection_m in np.concatenate([np.linspace(0.0, -0.08, 60), np.linspace(0.04, 0.0, 40)]):
        force_n = strategy.compute(float(deflection_m), 0.1, 0.0)
        np.testing.assert_allclose(strategy.alpha, polytope_weights(np.array([strategy.rho]), vertex_set.bounds),
                                   atol=1e-15)
        u = reference.output(polytope_weights(np.array([strategy.rho]), vertex_set.bounds), float(deflection_m))
        reference.commit(u, u)
        assert force_n == pytest.approx(u - strategy.c0_n_s_per_m * 0.1, rel=1e-12, abs=1e-9)
        strategy.commit(force_n)
        rhos.append(strategy.rho)
    assert min(rhos) == pytest.approx(0.1) and max(rhos) == pytest.approx(0.9)  # the sweep crossed the range



# --- several inputs: [deflection_m, sprung_accel_m_s2] ------------------------------------------

BOTH = ("deflection_m", "sprung_accel_m_s2")


def test_two_input_blend_equals_the_matrix_formula_on_random_data(vertex_set_factory) -> None:
    """Random alpha and measurements at every sample: the generated blend is sum_i alpha_i [A_i B_i; C_i D_i]."""
    vertex_set = vertex_set_factory([20000.0, 5000.0], sky_n_s_per_m=(2000.0, 800.0))
    assert vertex_set.inputs == BOTH and vertex_set.vertices[0].discrete.B.shape == (7, 2)
    assert np.all(vertex_set.vertices[0].discrete.D != 0.0)  # Tustin: a direct acceleration term
    rng = np.random.default_rng(7)
    controller = BlendedController(vertex_set, anti_windup="none")
    assert controller.inputs == BOTH
    mats = [v.discrete for v in vertex_set.vertices]
    x = np.zeros((controller.order, 1))
    for _ in range(300):
        t = rng.uniform()
        alpha = [1.0 - t, t]
        y = np.array([[rng.normal(0.0, 0.02)], [rng.normal(0.0, 2.0)]])
        blend = {m: alpha[0] * getattr(mats[0], m) + alpha[1] * getattr(mats[1], m) for m in "ABCD"}
        u = controller.output(alpha, (float(y[0, 0]), float(y[1, 0])))
        assert u == pytest.approx(float((blend["C"] @ x + blend["D"] @ y)[0, 0]), rel=1e-12, abs=1e-9)
        assert controller.state_output == pytest.approx(float((blend["C"] @ x)[0, 0]), rel=1e-12, abs=1e-9)
        controller.commit(u, u)
        x = blend["A"] @ x + blend["B"] @ y
        np.testing.assert_allclose(controller.state, x.ravel(), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("order", [BOTH, BOTH[::-1], ("sprung_accel_m_s2",)])
def test_strategy_passes_the_measurements_in_the_file_input_order(vertex_set_factory, order) -> None:
    """compute(z_def, z_def', z_s'') hands the controller y in its file's order, whatever that order."""
    from dataclasses import replace

    from suspension_core.state_space import StateSpace
    base = vertex_set_factory([20000.0], sky_n_s_per_m=(2000.0,))
    columns = [BOTH.index(name) for name in order]

    def permuted(m):
        return StateSpace(m.A, m.B[:, columns], m.C, m.D[:, columns])
    vertex_set = replace(base, inputs=order, vertices=tuple(
        replace(v, continuous=permuted(v.continuous), discrete=permuted(v.discrete)) for v in base.vertices))
    strategy = HinfStrategy(vertex_set, None, anti_windup="none", divergence_force_n=1e9)
    measured = measurements_for(BOTH)
    forces = []
    for deflection_m, accel_m_s2 in measured:
        forces.append(strategy.compute(float(deflection_m), 0.1, float(accel_m_s2)))
        strategy.commit(forces[-1])
    expected = reference_response(vertex_set.vertices[0].discrete, measured[:, columns]) - 1500.0 * 0.1
    np.testing.assert_allclose(forces, expected, rtol=1e-12, atol=1e-9)
    assert np.ptp(expected) > 50.0


def test_every_controller_input_is_measured_by_the_runtime() -> None:
    from suspension_core.linear_models import CONTROLLER_INPUTS
    assert tuple(CONTROLLER_INPUTS) == HinfStrategy.MEASURED_INPUTS


def test_conditioned_update_with_two_inputs_uses_the_deflection_channel(vertex_set_factory) -> None:
    """The realizable measurement changes z_def only: x[k+1] = A x + B [y_r, z_s''], C x + D [y_r, z_s''] = u_applied."""
    vertex_set = vertex_set_factory([300.0], sky_n_s_per_m=(500.0,))
    assert conditioning_check(vertex_set) == ""
    d = vertex_set.vertices[0].discrete
    controller = BlendedController(vertex_set, anti_windup="conditioned")
    for y in road_like_inputs(50):
        u = controller.output([1.0], (y, 2.0 * y))
        controller.commit(u, u)
    x = controller.state.reshape(-1, 1)
    y = np.array([[0.05], [-1.5]])
    u = controller.output([1.0], (0.05, -1.5))
    applied = 0.3 * u
    controller.commit(applied, u)
    y_r = np.array([[(applied - float((d.C @ x)[0, 0]) - d.D[0, 1] * y[1, 0]) / d.D[0, 0]], y[1]])
    assert float((d.C @ x + d.D @ y_r)[0, 0]) == pytest.approx(applied, rel=1e-12)
    np.testing.assert_allclose(controller.state, (d.A @ x + d.B @ y_r).ravel(), rtol=1e-10, atol=1e-12)


def test_anti_windup_choice_without_a_deflection_input(vertex_set_factory) -> None:
    """No deflection input: conditioned is refused with the reason, auto falls back to the observer or none."""
    from dataclasses import replace

    from suspension_control.runtime.blended_controller import choose_anti_windup, observer_gains
    from suspension_core.state_space import StateSpace
    base = vertex_set_factory([300.0], sky_n_s_per_m=(500.0,))

    def accel_only(m):
        return StateSpace(m.A, m.B[:, 1:], m.C, m.D[:, 1:])
    vertex_set = replace(base, inputs=("sprung_accel_m_s2",), vertices=tuple(
        replace(v, continuous=accel_only(v.continuous), discrete=accel_only(v.discrete)) for v in base.vertices))
    assert "no deflection_m input" in conditioning_check(vertex_set)
    with pytest.raises(ValueError, match="no deflection_m input"):
        choose_anti_windup(vertex_set, "conditioned")
    with pytest.raises(ValueError, match="deflection_m"):
        BlendedController(vertex_set, "conditioned")
    mode, gains, note = choose_anti_windup(vertex_set, "auto")
    assert mode in ("observer", "none") and "no deflection_m input" in note
    # The observer gain is built on (A, C) whatever the inputs (B and D only size Q and R).
    for vs in (vertex_set, base):
        gains, reason = observer_gains(vs)
        assert reason == "" and gains.shape == (1, base.vertices[0].discrete.A.shape[0])
