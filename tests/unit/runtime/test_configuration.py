"""Parameters -> strategy: the shipped YAML files, and refusals that name the problem."""
import math
from pathlib import Path

import pytest
import yaml

from suspension_control.runtime.configuration import (PARAMETERS, SPECS, BackgroundBuilder, SetupError,
                                                      build_controller, jump_limit_samples)
from suspension_core.parameters import check_runtime_change, check_value, runtime_envelope
from suspension_control.runtime.strategies import HinfStrategy, LeakyIntegrator, PassiveStrategy, SkyhookStrategy

REPO = Path(__file__).resolve().parents[3]
STRATEGY_FILES = {"passive": PassiveStrategy, "skyhook": SkyhookStrategy, "lti_comfort": HinfStrategy,
                  "lti_roadholding": HinfStrategy, "lpv": HinfStrategy}


def params_of(name: str) -> dict:
    data = yaml.safe_load((REPO / "config" / "nodes" / "controller" / f"{name}.yaml").read_text())
    return data["controller_node"]["ros__parameters"]


@pytest.mark.parametrize("name", sorted(STRATEGY_FILES))
def test_shipped_params_files_build(name: str) -> None:
    values = params_of(name)
    for key, value in values.items():   # types exactly as declared: ROS refuses 3000 for a double
        assert key in SPECS, key
        assert type(value) is type(SPECS[key].default), (key, value)
        assert check_value(SPECS[key], value) is None, key
    setup = build_controller(values, base_dir=REPO)
    assert isinstance(setup.strategy, STRATEGY_FILES[name])
    assert setup.settings.force_limit_n == 3000.0


def test_every_parameter_has_a_description_and_numbers_a_range() -> None:
    for spec in PARAMETERS:
        assert spec.description
        if isinstance(spec.default, (int, float)) and not isinstance(spec.default, bool):
            assert spec.low is not None and spec.low <= spec.default <= spec.high, spec.name


@pytest.mark.parametrize("values, words", [
    ({"strategy": "lpv", "controller_file": "config/controllers/lti_comfort.yaml"}, ["lti_comfort.yaml", "rho1"]),
    ({"strategy": "lti", "controller_file": "config/controllers/lpv.yaml"}, ["lpv.yaml", "one-vertex"]),
    ({"strategy": "lti", "controller_file": "nowhere.yaml"}, ["nowhere.yaml", "cannot read"]),
    ({"strategy": "lti", "controller_file": ""}, ["controller_file"]),
    ({"strategy": "lti", "controller_file": "config/controllers/lpv.yaml", "sample_time_s": 0.002},
     ["one-vertex"]),
    ({"strategy": "lpv", "controller_file": "config/controllers/lpv.yaml", "sample_time_s": 0.002},
     ["sample_time_s"]),
    ({"strategy": "lpv", "controller_file": "config/controllers/lpv.yaml", "rho_max": 10.0},
     ["outside", "bounds"]),  # beyond any design's scheduling bounds
    ({"force_limit_n": -1.0}, ["force_limit_n", "outside"]),
    ({"strategy": "magic"}, ["strategy", "magic"]),
    ({"no_such_parameter": 1}, ["no_such_parameter"]),
    ({"strategy": "skyhook", "skyhook_file": "nowhere.yaml"}, ["skyhook_file", "nowhere.yaml"]),
])
def test_bad_values_are_refused_naming_the_problem(values: dict, words: list) -> None:
    with pytest.raises(SetupError) as err:
        build_controller(values, base_dir=REPO)
    for word in words:
        assert word in str(err.value), str(err.value)


def test_corrupt_controller_file_names_file_and_field(tmp_path: Path) -> None:
    text = (REPO / "config" / "controllers" / "lpv.yaml").read_text()
    path = tmp_path / "edited.yaml"
    path.write_text(text.replace("c0_n_s_per_m: 1500.0", "c0_n_s_per_m: 1400.0"))
    with pytest.raises(SetupError) as err:
        build_controller({"strategy": "lpv", "controller_file": str(path)}, base_dir=REPO)
    assert "edited.yaml" in str(err.value) and "design_hash" in str(err.value)


def test_passive_table_reproduces_the_damper_curve() -> None:
    from suspension_core.tables import load_suspension_tables
    setup = build_controller({"strategy": "passive", "passive_damper": "table"}, base_dir=REPO)
    tables = load_suspension_tables(REPO / "config" / "vehicle" / "suspension_tables.yaml")
    for rate in (-1.2, -0.3, 0.0, 0.12, 0.8):
        assert setup.strategy.compute(0.0, rate, 0.0) == pytest.approx(-tables.damper_force_n(rate))
    assert setup.strategy.compute(0.0, 0.4, 0.0) > -1500.0 * 0.4  # rebound above the knee: softer than c


def test_leaky_integrator_recovers_the_velocity_of_an_oscillation() -> None:
    dt, tau, f = 1e-3, 1.0, 2.0
    w = 2 * math.pi * f
    estimator = LeakyIntegrator(tau, dt)
    amplitude = 0.01
    estimates, truth = [], []
    for k in range(int(10.0 / dt)):
        t = k * dt
        estimates.append(estimator.update(-amplitude * w * w * math.sin(w * t)))
        truth.append(amplitude * w * math.cos(w * t))
    tail = slice(int(8.0 / dt), None)
    ratio = max(abs(e) for e in estimates[tail]) / max(abs(v) for v in truth[tail])
    expected = w * tau / math.hypot(1.0, w * tau)   # |j w tau / (1 + j w tau)|
    assert ratio == pytest.approx(expected, rel=0.01)
    assert abs(sum(estimates[tail]) / len(estimates[tail])) < 1e-3 * amplitude * w * 10  # no drift


def test_skyhook_strategy_applies_the_design_law() -> None:
    from suspension_core.skyhook import load_skyhook_parameters, skyhook_force
    setup = build_controller({"strategy": "skyhook"}, base_dir=REPO)
    alpha, c_sky = load_skyhook_parameters(REPO / "config" / "controllers" / "skyhook.yaml")
    strategy = setup.strategy
    reference = LeakyIntegrator(1.0, 1e-3)
    for k in range(500):
        accel, rate = math.sin(k * 0.01), 0.1 * math.cos(k * 0.02)
        force = strategy.compute(0.0, rate, accel)
        assert force == pytest.approx(skyhook_force(reference.update(accel), rate, alpha, c_sky))


def test_two_input_file_builds_and_bad_inputs_are_refused(tmp_path: Path, acceleration_feedback,
                                                          write_controller_file) -> None:
    """A [z_def, z_s''] file: the strategy takes both (logged); an unknown input refuses, naming file and field."""
    from suspension_core.linear_models import static_gain_controller
    law = acceleration_feedback(static_gain_controller([[-5000.0]]), 2000.0)
    path = write_controller_file(tmp_path / "two.yaml", law, ("deflection_m", "sprung_accel_m_s2"))
    setup = build_controller({"strategy": "lti", "controller_file": str(path)}, base_dir=REPO)
    assert setup.strategy.controller.inputs == ("deflection_m", "sprung_accel_m_s2")
    assert "controller inputs: deflection_m, sprung_accel_m_s2" in setup.notes
    bad = tmp_path / "bad.yaml"
    bad.write_text(path.read_text().replace("inputs: [deflection_m, sprung_accel_m_s2]",
                                            "inputs: [deflection_m, sprung_jerk_m_s3]"))
    with pytest.raises(SetupError) as err:
        build_controller({"strategy": "lti", "controller_file": str(bad)}, base_dir=REPO)
    assert str(bad) in str(err.value) and "inputs[1]" in str(err.value) and "sprung_jerk_m_s3" in str(err.value)


# ----------------------------------------------------------------------------- safety parameters at run time

#: The safety net: read-only at run time, or changed only in the conservative direction.
READ_ONLY_SAFETY = ("force_limit_n", "failsafe_damping_n_s_m")
AT_MOST_START = ("stale_timeout_s", "deflection_margin_m", "max_deflection_rate_m_s", "max_sprung_accel_m_s2",
                 "divergence_force_factor")
AT_LEAST_START = ("recovery_samples", "transfer_time_s")


def test_safety_parameters_are_read_only_or_tighten_only() -> None:
    for name in READ_ONLY_SAFETY:
        assert not SPECS[name].runtime and "read-only at run time" in SPECS[name].description, name
    for name in AT_MOST_START + AT_LEAST_START:
        spec = SPECS[name]
        assert spec.runtime and spec.envelope and "the start value is the bound" in spec.description, name
    assert {s.name for s in PARAMETERS if s.envelope} == set(AT_MOST_START + AT_LEAST_START)


@pytest.mark.parametrize("name, start, allowed, refused", [
    ("max_deflection_rate_m_s", 5.0, [0.01, 1.0, 5.0], [5.5, 100.0]),
    ("max_sprung_accel_m_s2", 200.0, [1.0, 200.0], [1e5]),
    ("deflection_margin_m", 0.02, [0.0, 0.01], [0.03, 1.0]),
    ("stale_timeout_s", 0.02, [0.001, 0.02], [0.05, 10.0]),
    ("divergence_force_factor", 10.0, [1.0, 10.0], [11.0, 1e6]),
    ("recovery_samples", 20, [20, 1000], [19, 1]),
    ("transfer_time_s", 0.1, [0.1, 5.0], [0.05, 0.0]),
])
def test_runtime_envelope_fixed_at_start(name: str, start, allowed: list, refused: list) -> None:
    spec = SPECS[name]
    for value in allowed:
        assert check_runtime_change(spec, start, value) is None, value
    for value in refused:
        reason = check_runtime_change(spec, start, value)
        assert reason and name in reason and str(start) in reason and "envelope" in reason, reason


def test_read_only_safety_parameters_are_refused_naming_them() -> None:
    for name, value in (("force_limit_n", 1e5), ("force_limit_n", 10.0), ("failsafe_damping_n_s_m", 0.0)):
        reason = check_runtime_change(SPECS[name], SPECS[name].default, value)
        assert reason and name in reason and "read-only" in reason
    assert runtime_envelope(SPECS["strategy"], "lpv") is None
    assert check_runtime_change(SPECS["rho_min"], 0.1, 0.5) is None  # not a safety parameter


def test_jump_limit_is_the_stale_timeout_in_samples() -> None:
    assert jump_limit_samples({"stale_timeout_s": 0.02, "sample_time_s": 1e-3}) == 20
    assert jump_limit_samples({"stale_timeout_s": 1e-3, "sample_time_s": 1e-2}) == 1


# ----------------------------------------------------------------------------- run-time builds


def test_background_build_returns_the_setup_or_its_refusal() -> None:
    builder = BackgroundBuilder(30.0)
    setup = builder.build({"strategy": "passive"}, base_dir=REPO)
    assert isinstance(setup.strategy, PassiveStrategy)
    with pytest.raises(SetupError, match="nowhere.yaml"):
        builder.build({"strategy": "lti", "controller_file": "nowhere.yaml"}, "parameter 'controller_file'",
                      base_dir=REPO)


def test_background_build_times_out_and_refuses_while_the_late_one_runs() -> None:
    """The shipped LPV file takes far more than 1 ms to load and build (about 0.3 s here)."""
    builder = BackgroundBuilder(1e-3)
    lpv = params_of("lpv")
    with pytest.raises(SetupError) as err:
        builder.build(lpv, "parameter 'controller_file' (lpv.yaml)", base_dir=REPO)
    assert "controller_file" in str(err.value) and "load_timeout_s" in str(err.value)
    if builder.busy:  # normally; it may have ended meanwhile on an idle machine
        with pytest.raises(SetupError, match="still loading"):
            builder.build({"strategy": "passive"}, base_dir=REPO)
    builder._late.join(60.0)
    assert not builder.busy
    builder.timeout_s = 30.0  # (a build of 1 ms may not be done in 1 ms on a loaded machine)
    assert isinstance(builder.build({"strategy": "passive"}, base_dir=REPO).strategy, PassiveStrategy)


@pytest.mark.parametrize("kind", ["alias_bomb", "dev_zero", "fifo", "too_big"])
def test_hostile_controller_files_are_refused_at_once(tmp_path: Path, alias_bomb: Path, kind: str) -> None:
    """What a run-time controller_file may point at: refused naming the file, before any work."""
    import os
    import tracemalloc
    from suspension_core.yaml_io import MAX_YAML_FILE_BYTES
    if kind == "alias_bomb":
        path = alias_bomb
    elif kind == "dev_zero":
        path = Path("/dev/zero")
    elif kind == "fifo":
        path = tmp_path / "fifo.yaml"
        os.mkfifo(path)
    else:
        path = tmp_path / "big.yaml"
        path.write_text("x: [" + "0," * (MAX_YAML_FILE_BYTES // 2) + "0]\n")
    tracemalloc.start()
    try:
        with pytest.raises(SetupError) as err:
            BackgroundBuilder(30.0).build({"strategy": "lpv", "controller_file": str(path)}, base_dir=REPO)
        _, peak_bytes = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    message = str(err.value)
    assert str(path) in message and "\n" not in message
    # Refused before anything is built from the file: the bomb would take gigabytes.
    assert peak_bytes < 4 * MAX_YAML_FILE_BYTES
    assert {"alias_bomb": "aliases", "dev_zero": "character device", "fifo": "FIFO",
            "too_big": "MAX_YAML_FILE_BYTES"}[kind] in message

