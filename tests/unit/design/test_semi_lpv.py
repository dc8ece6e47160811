"""The semi-active LPV (config/design/semi_lpv.yaml): W_u scheduled on the damper's saturation, its
verification and criterion terms, and its run-time scheduler."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from suspension_control.design.criterion import controller_terms, passive_terms
from suspension_control.design.design_config import load_design
from suspension_control.design.interpolated import common_lyapunov_margin
from suspension_control.runtime.scheduling import SaturationScheduler, SaturationSettings
from suspension_control.runtime.strategies import HinfStrategy
from suspension_core.controller_file import load_vertex_controllers
from suspension_core.damper import DamperMap, load_damper_map
from suspension_core.errors import ConfigError
from suspension_core.linear_models import controller_loop

REPO = Path(__file__).resolve().parents[3]
SHIPPED = REPO / "config" / "controllers" / "semi_lpv.yaml"
DAMPER = REPO / "config" / "vehicle" / "semi_active_damper.yaml"


def test_the_design_schedules_only_the_control_weight() -> None:
    spec = load_design(REPO / "config" / "design" / "semi_lpv.yaml")
    ends = [spec.plant_at({"saturation": s}) for s in (0.0, 0.5, 1.0)]
    assert spec.rho_at({"saturation": 0.0}) == spec.rho_at({"saturation": 1.0}) == (0.2, 0.2)
    # W_u in SI: 5e-2 per kN, times 1 at the realizable end and 100 at the saturated end; linear between.
    assert [p.D12[2, 0] for p in ends] == pytest.approx([5e-5, 5e-5 * 50.5, 5e-3], rel=1e-12)
    for p in ends[1:]:
        for name in ("A", "B1", "B2", "C1", "C2", "D21"):
            assert np.array_equal(getattr(p, name), getattr(ends[0], name))


def test_the_vertices_are_stable_and_the_lpv_verification_passes() -> None:
    spec = load_design(REPO / "config" / "design" / "semi_lpv.yaml")
    shipped = load_vertex_controllers(SHIPPED)
    check = shipped.metadata["verification"]
    assert check["frozen_grid_points"] >= 41 and check["frozen_max_real_eig"] < 0.0
    assert check["common_lyapunov_margin"] < 0.0
    vehicle, c0 = spec.vehicle, shipped.c0_n_s_per_m
    loops = []
    for vertex in shipped.vertices:
        # Output-blended: each end's own controller states run all the time, so they are stable.
        assert np.max(np.linalg.eigvals(vertex.continuous.A).real) < 0.0
        loop = controller_loop(vehicle, vertex.continuous, c0, shipped.inputs)
        assert np.max(np.linalg.eigvals(loop.A).real) < 0.0
        loops.append(loop.A)
    # Independently of the file's record: one Lyapunov matrix for both end loops (any rate of the saturation).
    assert common_lyapunov_margin(loops) < 0.0
    # Frozen in between, with the generalized plant of that point (its W_u).
    for s in np.linspace(0.0, 1.0, 11):
        k = shipped.blended([s], form="continuous")
        assert np.max(np.linalg.eigvals(controller_loop(vehicle, k, c0, shipped.inputs).A).real) < 0.0


def test_the_criterion_terms_at_each_end_against_passive() -> None:
    """Realizable end: the comfort design (lti_comfort's terms); saturated end: the passive car."""
    shipped = load_vertex_controllers(SHIPPED)
    comfort = load_vertex_controllers(REPO / "config" / "controllers" / "lti_comfort.yaml")
    vehicle = shipped.vehicle()
    passive = passive_terms(vehicle)
    ends = [controller_terms(vehicle, v.continuous, shipped.c0_n_s_per_m, shipped.inputs) / passive
            for v in shipped.vertices]
    reference = controller_terms(vehicle, comfort.vertices[0].continuous, comfort.c0_n_s_per_m,
                                 comfort.inputs) / passive
    assert ends[0] == pytest.approx(reference, rel=1e-3)
    assert ends[0][0] < 1.0 and ends[0][1] < 0.5
    assert ends[1] == pytest.approx(np.ones(4), abs=5e-3)


def test_a_scheduled_control_weight_needs_the_interpolated_method(tmp_path: Path, edited_design) -> None:
    def polytopic(design: dict) -> None:
        design["scheduling"]["method"] = "polytopic"

    with pytest.raises(ConfigError) as info:
        load_design(edited_design(tmp_path, "semi_lpv", polytopic))
    assert info.value.field == "design.scheduling.u_gain_factor" and "interpolated" in str(info.value)

    def bad_factor(design: dict) -> None:
        design["scheduling"]["u_gain_factor"] = {"at_min": 1.0, "at_max": 0.0}

    with pytest.raises(ConfigError) as info:
        load_design(edited_design(tmp_path, "semi_lpv", bad_factor))
    assert info.value.field == "design.scheduling.u_gain_factor.at_max"


def _scheduler(**settings) -> SaturationScheduler:
    return SaturationScheduler(SaturationSettings(**settings), load_damper_map(DAMPER), 1e-3)


def test_an_achievable_request_maps_to_the_nominal_end_and_an_unachievable_one_to_the_other() -> None:
    """The damper gives -c v with 300 <= c <= 4000 N s/m; at v = 0.2 m/s: -60 .. -800 N."""
    sched = _scheduler(attack_time_constant_s=0.0, release_time_constant_s=0.0)
    assert sched.record_request(-300.0, 0.2) == 0.0  # c = 1500: inside the map
    assert sched.update(0.0, 0.2) == 0.0
    # Pushing with the motion: the nearest the damper gives is its softest force, -60 N.
    assert sched.record_request(500.0, 0.2) == pytest.approx(560.0)
    assert sched.update(0.0, 0.2) == 1.0
    # Beyond the hardest setting by 105 N: halfway between the deadband (10 N) and 200 N.
    assert sched.record_request(-905.0, 0.2) == pytest.approx(105.0)
    assert sched.update(0.0, 0.2) == pytest.approx(0.5)
    assert sched.record_request(-805.0, 0.2) == pytest.approx(5.0)  # within the deadband
    assert sched.update(0.0, 0.2) == 0.0
    # At rest the damper gives nothing: a small request there is no saturation, a large one is.
    sched.record_request(8.0, 0.0)
    assert sched.update(0.0, 0.0) == 0.0
    sched.record_request(-400.0, 0.0)
    assert sched.update(0.0, 0.0) == 1.0


def test_the_filter_follows_with_its_time_constants() -> None:
    sched = _scheduler(attack_time_constant_s=0.005, release_time_constant_s=0.02)
    sched.record_request(500.0, 0.2)
    values = [sched.update(0.0, 0.2) for _ in range(30)]
    # Backward Euler: 1 - (5/6)^n toward the saturated end.
    assert values[0] == pytest.approx(1.0 / 6.0) and values[29] == pytest.approx(1.0 - (5.0 / 6.0) ** 30)
    sched.record_request(-300.0, 0.2)
    before = sched.rho
    assert sched.update(0.0, 0.2) == pytest.approx(before * 20.0 / 21.0)
    sched.reset()
    assert sched.rho == 0.0 and sched.shortfall_n == 0.0
    sched.reset(3.0)
    assert sched.rho == 1.0


def test_bad_settings_are_refused_naming_the_field() -> None:
    damper = DamperMap.linear_map(300.0, 4000.0)
    for settings, name in ((SaturationSettings(deadband_n=300.0), "deadband_n"),
                           (SaturationSettings(rho_min=1.0), "rho_min"),
                           (SaturationSettings(release_time_constant_s=-1.0), "release_time_constant_s")):
        with pytest.raises(ValueError, match=name):
            SaturationScheduler(settings, damper, 1e-3)


def test_the_hinf_strategy_runs_the_semi_active_lpv_on_its_scheduler() -> None:
    """HinfStrategy takes the scheduler as it takes DeflectionScheduler: at the nominal end the
    request is the realizable end's controller alone, and a saturated request moves the blend."""
    shipped = load_vertex_controllers(SHIPPED)
    damper = load_damper_map(DAMPER)
    sched = SaturationScheduler(SaturationSettings(), damper, shipped.sample_time_s)
    strategy = HinfStrategy(shipped, sched, "none", 1e5)
    assert strategy.alpha == [1.0, 0.0]
    force = strategy.compute(0.01, 0.2, 0.5)
    assert np.isfinite(force)
    strategy.commit(damper.force_n(damper.level_for_force(force, 0.2), 0.2))
    sched.record_request(900.0, 0.2)  # a request pushing with the motion
    strategy.compute(0.01, 0.2, 0.5)
    assert strategy.rho > 0.0 and strategy.alpha[1] == pytest.approx(strategy.rho)


def test_the_implemented_ends_are_those_of_the_file() -> None:
    """The file's scheduling parameter, inputs and the scheduled W_u factor (hashed) are the design's."""
    spec = load_design(REPO / "config" / "design" / "semi_lpv.yaml")
    shipped = load_vertex_controllers(SHIPPED)
    assert shipped.parameter_names == ("saturation",) and shipped.inputs == spec.sensors.inputs
    assert shipped.metadata["scheduling"]["linear"]["u_gain_factor"] == {
        "parameter": "saturation", "at_min": 1.0, "at_max": 100.0}
