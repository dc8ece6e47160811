"""The Monte Carlo sweep's file, its samples and its task function (suspension_control.sweeps.monte_carlo).

Bad distributions are refused in one line naming the file and the field (through the command too,
exit 2); the nominal car gives exactly the criterion's nominal terms; an unstable car is a result
(``stable`` False), not an error; a sample's car depends on the seed and its index only.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from suspension_control.cli.sweep import main as sweep_main
from suspension_control.design.criterion import TERM_NAMES, controller_terms, passive_terms
from suspension_control.sweeps.monte_carlo import Distribution, evaluate_task, load_monte_carlo
from suspension_core.cli import EXIT_USAGE
from suspension_core.controller_file import load_vertex_controllers
from suspension_core.errors import ConfigError
from suspension_core.linear_models import ActuatorLag
from suspension_core.vehicle import load_vehicle

REPO = Path(__file__).resolve().parents[3]
LTI_FILE = REPO / "config" / "controllers" / "lti_comfort.yaml"


def _block(**overrides) -> dict:
    block = {"kind": "monte_carlo", "samples": 3, "seed": 7,
             "strategies": [{"name": "passive"}, {"name": "lti", "controller_file": str(LTI_FILE)}],
             "nominal": {"actuator_bandwidth_hz": 20.0},
             "parameters": {"sprung_mass_kg": {"distribution": "uniform", "low": 300.0, "high": 400.0}}}
    block.update(overrides)
    return block


@pytest.mark.parametrize("spec, field, words", [
    ({"distribution": "uniform", "low": 400.0, "high": 300.0}, "sprung_mass_kg.high", "must be > low"),
    ({"distribution": "uniform", "low": 300.0, "high": 300.0}, "sprung_mass_kg.high", "must be > low"),
    ({"distribution": "uniform", "low": -10.0, "high": 300.0}, "sprung_mass_kg.low", "> 0"),
    ({"distribution": "normal", "mean": 315.0, "std": 0.0}, "sprung_mass_kg.std", "must be > 0"),
    ({"distribution": "lognormal", "mean": 315.0, "std": -1.0}, "sprung_mass_kg.std", "must be > 0"),
    ({"distribution": "normal", "mean": 315.0, "std": 120.0}, "sprung_mass_kg.std", "cannot take"),
    ({"distribution": "triangular", "low": 1.0, "high": 2.0}, "sprung_mass_kg.distribution", "expected one of"),
    ({"distribution": "uniform", "low": 300.0}, "sprung_mass_kg.high", "required"),
])
def test_a_bad_distribution_is_refused_naming_its_field(spec, field, words) -> None:
    with pytest.raises(ConfigError) as caught:
        load_monte_carlo(_block(parameters={"sprung_mass_kg": spec}), "mc.yaml", [])
    assert caught.value.field == f"sweep.parameters.{field}" and words in caught.value.problem
    assert "\n" not in str(caught.value)


def test_noise_may_be_zero_but_not_negative() -> None:
    ok = {"deflection_noise_m": {"distribution": "uniform", "low": 0.0, "high": 1e-3}}
    load_monte_carlo(_block(parameters=ok), "mc.yaml", [])
    with pytest.raises(ConfigError, match="deflection_noise_m.std"):
        load_monte_carlo(_block(parameters={"deflection_noise_m": {"distribution": "normal", "mean": 1e-4,
                                                                   "std": 1e-4}}), "mc.yaml", [])
    with pytest.raises(ConfigError, match="unknown parameter"):
        load_monte_carlo(_block(parameters={"payload_kg": {"distribution": "uniform", "low": 1, "high": 2}}),
                         "mc.yaml", [])


def test_the_command_refuses_a_bad_distribution_in_one_line(tmp_path: Path, capsys) -> None:
    config = tmp_path / "bad.yaml"
    block = _block(parameters={"tire_stiffness_n_m": {"distribution": "normal", "mean": 2e5, "std": -5.0}})
    config.write_text(yaml.safe_dump({"sweep": block}))
    assert sweep_main([str(config), "--output", str(tmp_path / "out")]) == EXIT_USAGE
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("sweep: error: ") and str(config) in lines[0]
    assert "sweep.parameters.tire_stiffness_n_m.std" in lines[0]
    assert not (tmp_path / "out" / "results.parquet").exists()


def test_a_strategy_that_is_not_a_sweep_strategy_is_refused() -> None:
    with pytest.raises(ConfigError, match=r"strategies\[0\]\.strategy"):
        load_monte_carlo(_block(strategies=[{"name": "semi", "strategy": "semi_add"}]), "mc.yaml", [])
    with pytest.raises(ConfigError, match=r"strategies\[0\]\.no_such_parameter"):
        load_monte_carlo(_block(strategies=[{"name": "passive", "no_such_parameter": 1}]), "mc.yaml", [])


def test_a_sample_depends_on_the_seed_and_its_index_only() -> None:
    three = load_monte_carlo(_block(samples=3), "mc.yaml", []).tasks()
    five = load_monte_carlo(_block(samples=5), "mc.yaml", []).tasks()
    assert [t["task_id"] for t in three] == ["s0000-passive", "s0000-lti", "s0001-passive", "s0001-lti",
                                             "s0002-passive", "s0002-lti"]
    assert three == five[:6]
    masses = [t["sprung_mass_kg"] for t in three[::2]]
    assert len(set(masses)) == 3 and all(300.0 <= m <= 400.0 for m in masses)
    assert three[0]["sprung_mass_kg"] == three[1]["sprung_mass_kg"]   # one car for every strategy
    other_seed = load_monte_carlo(_block(seed=8), "mc.yaml", []).tasks()
    assert other_seed[0]["sprung_mass_kg"] != three[0]["sprung_mass_kg"]


def test_the_nominal_sample_gives_the_nominal_criterion_terms_exactly() -> None:
    sweep = load_monte_carlo(_block(), "mc.yaml", [])
    vehicle = load_vehicle(REPO / "config" / "vehicle" / "renault_scenic.yaml")
    actuator = ActuatorLag(20.0)
    lti = load_vertex_controllers(LTI_FILE)
    expected = {
        "passive": passive_terms(vehicle, actuator),
        "lti": controller_terms(vehicle, lti.blended((), form="continuous"), lti.c0_n_s_per_m, lti.inputs, actuator),
    }
    for label, terms in expected.items():
        row = evaluate_task(sweep, sweep.nominal_task(label), time_domain=False)
        assert row["stable"] is True and row["max_pole_real_1_s"] < 0.0
        assert [row[name] for name in TERM_NAMES] == [float(t) for t in terms]   # exactly
        assert row["hinf_zs_acc"] > 0.0 and row["hinf_zdef"] > 0.0


def test_an_unstable_sample_is_reported_unstable_not_an_error() -> None:
    sweep = load_monte_carlo(_block(), "mc.yaml", [])
    # The comfort LTI through a 0.5 Hz actuator: a pole in the right half-plane.
    task = dict(sweep.nominal_task("lti"), actuator_bandwidth_hz=0.5)
    row = evaluate_task(sweep, task)
    assert row["stable"] is False and row["max_pole_real_1_s"] > 0.0
    assert all(math.isnan(row[name]) for name in (*TERM_NAMES, "hinf_zs_acc", "hinf_zdef"))
    # The time domain still ran (the force bound holds the slow divergence within the travel of the run).
    assert all(math.isfinite(row[f"{s}_peak_abs_deflection_m"]) for s in ("step", "road"))
    nominal = evaluate_task(sweep, sweep.nominal_task("lti"))
    assert nominal["road_failsafe_updates"] == 0 and nominal["step_failsafe_updates"] == 0
    assert nominal["road_rms_deflection_m"] != row["road_rms_deflection_m"]


@pytest.mark.parametrize("strategy, field, words", [
    ({"name": "lti", "controller_file": "no_such_controller.yaml"}, "controller_file", "file not found"),
    ({"name": "lti", "strategy": "lti"}, "controller_file", "needs a vertex-controller file"),
    ({"name": "lpv", "controller_file": str(REPO / "config" / "controllers" / "lpv.yaml"), "rho_max": 5.0},
     "controller_file", "outside the controller's theta bounds"),
])
def test_a_bad_strategy_is_refused_at_load_naming_its_entry(strategy, field, words) -> None:
    with pytest.raises(ConfigError) as caught:
        load_monte_carlo(_block(strategies=[{"name": "passive"}, strategy]), "mc.yaml", [])
    assert caught.value.field == f"sweep.strategies[1].{field}" and words in caught.value.problem
    assert "\n" not in str(caught.value)


def test_a_strategy_file_is_found_from_the_sweep_files_folder(tmp_path: Path) -> None:
    (tmp_path / "mine.yaml").write_bytes(LTI_FILE.read_bytes())
    sweep = load_monte_carlo(_block(strategies=[{"name": "lti", "controller_file": "mine.yaml"}]),
                             str(tmp_path / "mc.yaml"), [tmp_path])
    assert sweep.strategies[0].values["controller_file"] == str(tmp_path / "mine.yaml")
    assert str(tmp_path / "mine.yaml") in sweep.files()


def test_the_fingerprint_sees_the_config_and_the_contents_of_the_files_it_reads(tmp_path: Path) -> None:
    from suspension_control.cli.sweep import load_sweep

    vehicle = tmp_path / "car.yaml"
    vehicle.write_bytes((REPO / "config" / "vehicle" / "renault_scenic.yaml").read_bytes())
    controller = tmp_path / "lti.yaml"
    controller.write_bytes(LTI_FILE.read_bytes())
    config = tmp_path / "mc.yaml"

    def fingerprint(**overrides) -> str:
        block = _block(vehicle_file="car.yaml", strategies=[{"name": "passive"},
                                                            {"name": "lti", "controller_file": "lti.yaml"}])
        block.update(overrides)
        config.write_text(yaml.safe_dump({"sweep": block}))
        return load_sweep(config)[4]

    first = fingerprint()
    assert fingerprint() == first
    changed = {"seed": fingerprint(seed=8), "force bound": fingerprint(force_bound_n=2000.0),
               "road": fingerprint(road={"road_class": "D"}), "step": fingerprint(step={"height_m": -0.03})}
    vehicle.write_text(vehicle.read_text() + "\n# a comment: the file's contents changed\n")
    changed["vehicle file"] = fingerprint()
    controller.write_text(controller.read_text() + "\n# changed\n")
    changed["controller file"] = fingerprint()
    assert len({first, *changed.values()}) == len(changed) + 1, changed


def test_adding_a_distribution_leaves_the_other_parameters_draws_unchanged() -> None:
    parameters = dict(_block()["parameters"], damping_n_s_m={"distribution": "uniform", "low": 1000.0, "high": 1600.0})
    one = load_monte_carlo(_block(parameters=parameters), "mc.yaml", []).tasks()
    # unsprung_mass_kg comes between the two in PARAMETERS' order: one stream for all would shift damping's draws.
    parameters["unsprung_mass_kg"] = {"distribution": "normal", "mean": 37.5, "std": 2.0}
    two = load_monte_carlo(_block(parameters=parameters), "mc.yaml", []).tasks()
    for name in ("sprung_mass_kg", "damping_n_s_m"):
        assert [t[name] for t in one] == [t[name] for t in two], name
    assert len({t["unsprung_mass_kg"] for t in two}) == 3


@pytest.mark.parametrize("distribution, mean, std", [
    (Distribution("uniform", 2.0, 5.0), 3.5, 3.0 / math.sqrt(12.0)),
    (Distribution("lognormal", 208000.0, 15000.0), 208000.0, 15000.0),
    # A normal truncated at +-3 std: the mean stays, the std shrinks by sqrt(1 - 6 phi(3) / (2 Phi(3) - 1)).
    (Distribution("normal", 37.5, 2.0), 37.5, 2.0 * math.sqrt(1.0 - 6.0 * math.exp(-4.5) / math.sqrt(2 * math.pi)
                                                               / math.erf(3.0 / math.sqrt(2.0)))),
])
def test_distribution_draws_have_the_given_mean_and_std(distribution, mean, std) -> None:
    rng = np.random.default_rng(16)
    n = 40000
    draws = np.array([distribution.draw(rng) for _ in range(n)])
    # Within 4 standard errors (mean: std / sqrt(n); std: about std / sqrt(2 n), a little more for skewed laws).
    assert abs(draws.mean() - mean) < 4.0 * std / math.sqrt(n)
    assert abs(draws.std() - std) < 4.0 * 1.5 * std / math.sqrt(2.0 * n)
    if distribution.kind == "normal":
        assert np.all(np.abs(draws - distribution.a) <= 3.0 * distribution.b)
        assert np.max(np.abs(draws - distribution.a)) > 2.5 * distribution.b   # truncated at 3 std, not before


def test_the_road_kpis_are_taken_after_the_roads_fade_in() -> None:
    from quarter_car_sim.actuator import ActuatorLimits
    from quarter_car_sim.roads import Iso8608Road
    from suspension_control.analysis.kpis import compute_kpis
    from suspension_control.runtime.configuration import build_controller
    from suspension_control.sweeps.closed_loop import simulate_closed_loop
    from suspension_control.sweeps.monte_carlo import time_figures

    sweep = load_monte_carlo(_block(road={"duration_s": 2.0}), "mc.yaml", [])
    task = sweep.nominal_task("passive")
    row = time_figures(sweep, sweep.strategies[0], task)
    values = dict(sweep.strategies[0].values, passive_damping_n_s_m=task["damping_n_s_m"])
    road = Iso8608Road("C", 20.0, 1, length_m=50.0)
    setup = build_controller(values)
    limits = ActuatorLimits(force_bound_n=sweep.force_bound_n, bandwidth_hz=20.0,
                            failsafe_damping_n_s_m=setup.settings.failsafe_damping_n_s_m)
    run, _ = simulate_closed_loop(sweep.vehicle, setup, road, 2.0, actuator=limits)
    after = compute_kpis(run, step_time_s=math.nan, window_s=(road.fade_in_s, None))
    whole = compute_kpis(run, step_time_s=math.nan)
    assert row["road_rms_accel_m_s2"] == pytest.approx(after.rms_accel_m_s2, rel=1e-9)
    assert abs(whole.rms_accel_m_s2 - after.rms_accel_m_s2) > 0.05 * after.rms_accel_m_s2
    with pytest.raises(ConfigError, match="road.duration_s"):
        load_monte_carlo(_block(road={"duration_s": 1.0}), "mc.yaml", [])
