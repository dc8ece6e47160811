"""Parameters -> strategy: the shipped YAML files, and refusals that name the problem."""
import math
from pathlib import Path

import pytest
import yaml

from suspension_control.runtime.configuration import (PARAMETERS, STRATEGY_BUILDERS, STRATEGY_NAMES, BackgroundBuilder,
                                                      build_controller, jump_limit_samples)
from suspension_control.runtime.strategies import HinfStrategy, LeakyIntegrator, PassiveStrategy, SkyhookStrategy
from suspension_core.errors import ConfigError
from suspension_core.parameters import ParameterError, check_runtime_change, check_value, runtime_envelope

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
        assert key in PARAMETERS, key
        assert type(value) is type(PARAMETERS[key].default), (key, value)
        assert check_value(PARAMETERS[key], value) is None, key
    setup = build_controller(values)
    assert isinstance(setup.strategy, STRATEGY_FILES[name])
    assert setup.settings.force_limit_n == 3000.0


def test_every_parameter_has_a_description_and_numbers_a_range() -> None:
    for spec in PARAMETERS:
        assert spec.description
        if isinstance(spec.default, (int, float)) and not isinstance(spec.default, bool):
            assert spec.low is not None and spec.low <= spec.default <= spec.high, spec.name


def test_the_strategy_parameter_takes_the_registered_strategies() -> None:
    assert PARAMETERS["strategy"].choices == STRATEGY_NAMES == tuple(STRATEGY_BUILDERS)
    assert set(STRATEGY_NAMES) == {"passive", "skyhook", "lti", "lpv", "semi_clipped", "semi_lpv",
                                   "semi_skyhook_two_state",
                                   "semi_skyhook_continuous", "semi_add", "semi_sh_add"}


@pytest.mark.parametrize("values, kind, words", [
    ({"strategy": "lpv", "controller_file": "config/controllers/lti_comfort.yaml"}, ConfigError,
     ["lti_comfort.yaml", "rho1", "parameter_names"]),
    ({"strategy": "lti", "controller_file": "config/controllers/lpv.yaml"}, ConfigError, ["lpv.yaml", "one-vertex"]),
    ({"strategy": "lti", "controller_file": "nowhere.yaml"}, ParameterError,
     ["parameter 'controller_file'", "nowhere.yaml", "file not found"]),
    ({"strategy": "lti", "controller_file": ""}, ParameterError, ["parameter 'controller_file'"]),
    ({"strategy": "lti", "controller_file": "config/controllers/lpv.yaml", "sample_time_s": 0.002}, ConfigError,
     ["one-vertex"]),
    ({"strategy": "lpv", "controller_file": "config/controllers/lpv.yaml", "sample_time_s": 0.002}, ConfigError,
     ["field 'sample_time_s'", "0.002"]),
    ({"strategy": "lpv", "controller_file": "config/controllers/lpv.yaml", "rho_max": 10.0}, ParameterError,
     ["outside", "bounds", "lpv.yaml"]),  # beyond any design's scheduling bounds
    ({"strategy": "lpv", "controller_file": "config/controllers/lpv.yaml", "rho_min": 0.9, "rho_max": 0.1},
     ParameterError, ["parameter 'rho_min'", "rho_max"]),
    ({"force_limit_n": -1.0}, ParameterError, ["force_limit_n", "outside"]),
    ({"strategy": "magic"}, ParameterError, ["strategy", "magic"]),
    ({"no_such_parameter": 1}, ParameterError, ["no_such_parameter"]),
    ({"strategy": "skyhook", "skyhook_file": "nowhere.yaml"}, ParameterError, ["skyhook_file", "nowhere.yaml"]),
    ({"vehicle_file": "config/controllers/skyhook.yaml"}, ConfigError, ["parameter 'vehicle_file'", "skyhook.yaml"]),
])
def test_bad_values_are_refused_naming_the_problem(values: dict, kind: type, words: list) -> None:
    with pytest.raises(ConfigError) as err:
        build_controller(values)
    assert type(err.value) is kind, repr(err.value)
    assert "\n" not in str(err.value)
    for word in words:
        assert word in str(err.value), str(err.value)


def test_corrupt_controller_file_names_file_and_field(tmp_path: Path) -> None:
    text = (REPO / "config" / "controllers" / "lpv.yaml").read_text()
    path = tmp_path / "edited.yaml"
    path.write_text(text.replace("c0_n_s_per_m: 1500.0", "c0_n_s_per_m: 1400.0"))
    with pytest.raises(ConfigError) as err:
        build_controller({"strategy": "lpv", "controller_file": str(path)})
    assert str(err.value).startswith(f"controller file {path}: field 'design_hash': "), str(err.value)


def test_passive_table_reproduces_the_damper_curve() -> None:
    from suspension_core.tables import load_suspension_tables
    setup = build_controller({"strategy": "passive", "passive_damper": "table"})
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
    setup = build_controller({"strategy": "skyhook"})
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
    setup = build_controller({"strategy": "lti", "controller_file": str(path)})
    assert setup.strategy.controller.inputs == ("deflection_m", "sprung_accel_m_s2")
    assert "controller inputs: deflection_m, sprung_accel_m_s2" in setup.notes
    bad = tmp_path / "bad.yaml"
    bad.write_text(path.read_text().replace("inputs: [deflection_m, sprung_accel_m_s2]",
                                            "inputs: [deflection_m, sprung_jerk_m_s3]"))
    with pytest.raises(ConfigError) as err:
        build_controller({"strategy": "lti", "controller_file": str(bad)})
    assert str(bad) in str(err.value) and "inputs[1]" in str(err.value) and "sprung_jerk_m_s3" in str(err.value)


# ----------------------------------------------------------------------------- safety parameters at run time

#: The safety net: read-only at run time, or changed only in the conservative direction.
READ_ONLY_SAFETY = ("force_limit_n", "failsafe_damping_n_s_m")
AT_MOST_START = ("stale_timeout_s", "deflection_margin_m", "max_deflection_rate_m_s", "max_sprung_accel_m_s2",
                 "divergence_force_factor")
AT_LEAST_START = ("recovery_samples", "transfer_time_s")


def test_safety_parameters_are_read_only_or_tighten_only() -> None:
    for name in READ_ONLY_SAFETY:
        assert not PARAMETERS[name].runtime and "read-only at run time" in PARAMETERS[name].description, name
    for name in AT_MOST_START + AT_LEAST_START:
        spec = PARAMETERS[name]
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
    spec = PARAMETERS[name]
    for value in allowed:
        assert check_runtime_change(spec, start, value) is None, value
    for value in refused:
        reason = check_runtime_change(spec, start, value)
        assert reason and name in reason and str(start) in reason and "envelope" in reason, reason


def test_read_only_safety_parameters_are_refused_naming_them() -> None:
    for name, value in (("force_limit_n", 1e5), ("force_limit_n", 10.0), ("failsafe_damping_n_s_m", 0.0)):
        reason = check_runtime_change(PARAMETERS[name], PARAMETERS[name].default, value)
        assert reason and name in reason and "read-only" in reason
    assert runtime_envelope(PARAMETERS["strategy"], "lpv") is None
    assert check_runtime_change(PARAMETERS["rho_min"], 0.1, 0.5) is None  # not a safety parameter


def test_jump_limit_is_the_stale_timeout_in_samples() -> None:
    assert jump_limit_samples({"stale_timeout_s": 0.02, "sample_time_s": 1e-3}) == 20
    assert jump_limit_samples({"stale_timeout_s": 1e-3, "sample_time_s": 1e-2}) == 1


# ----------------------------------------------------------------------------- run-time builds


def test_background_build_returns_the_setup_or_its_refusal() -> None:
    builder = BackgroundBuilder(30.0)
    setup = builder.build({"strategy": "passive"})
    assert isinstance(setup.strategy, PassiveStrategy)
    with pytest.raises(ParameterError, match="nowhere.yaml"):
        builder.build({"strategy": "lti", "controller_file": "nowhere.yaml"}, "parameter 'controller_file'")


def test_background_build_times_out_and_refuses_while_the_late_one_runs() -> None:
    """The shipped LPV file takes far more than 1 ms to load and build (about 0.3 s here)."""
    builder = BackgroundBuilder(1e-3)
    lpv = params_of("lpv")
    with pytest.raises(TimeoutError) as err:
        builder.build(lpv, "parameter 'controller_file' (lpv.yaml)")
    assert "controller_file" in str(err.value) and "load_timeout_s" in str(err.value)
    if builder.busy:  # normally; it may have ended meanwhile on an idle machine
        with pytest.raises(TimeoutError, match="still loading"):
            builder.build({"strategy": "passive"})
    builder._late.join(60.0)
    assert not builder.busy
    builder.timeout_s = 30.0  # (a build of 1 ms may not be done in 1 ms on a loaded machine)
    assert isinstance(builder.build({"strategy": "passive"}).strategy, PassiveStrategy)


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
        with pytest.raises(ConfigError) as err:
            BackgroundBuilder(30.0).build({"strategy": "lpv", "controller_file": str(path)})
        _, peak_bytes = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    message = str(err.value)
    assert str(path) in message and "\n" not in message
    # Refused before anything is built from the file: the bomb would take gigabytes.
    assert peak_bytes < 4 * MAX_YAML_FILE_BYTES
    assert {"alias_bomb": "aliases", "dev_zero": "character device", "fifo": "FIFO",
            "too_big": "MAX_YAML_FILE_BYTES"}[kind] in message



# ----------------------------------------------------------------------------- the path policy


def test_relative_files_are_found_in_the_working_folder_then_the_repository(tmp_path: Path, monkeypatch) -> None:
    """suspension_core.paths.resolve_path: the working folder first, then $SUSPENSION_ROOT."""
    import shutil

    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("SUSPENSION_ROOT", str(REPO))
    values = {"strategy": "lti", "controller_file": "config/controllers/lti_comfort.yaml"}
    setup = build_controller(values)
    assert setup.controller_path == (REPO / values["controller_file"]).resolve()
    assert setup.controller_file == values["controller_file"]  # reported as the parameter names it
    local = tmp_path / values["controller_file"]
    local.parent.mkdir(parents=True)
    shutil.copy(REPO / values["controller_file"], local)
    assert build_controller(values).controller_path == local.resolve()
    monkeypatch.delenv("SUSPENSION_ROOT")
    with pytest.raises(ParameterError, match="parameter 'vehicle_file': file not found"):
        build_controller(values)  # the vehicle is only in the repository
