"""Road profiles, ISO 8608 roughness and scenario files."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy import signal

from quarter_car_sim.plant import RoadProfile
from quarter_car_sim.roads import (ISO8608_GD_N0_M3, BumpRoad, ChirpRoad, CsvRoad, FlatRoad, Iso8608Road, PotholeRoad,
                                   SineRoad, StepRoad, SumRoad, iso8608_gd_n0_m3, iso8608_profile_m)
from quarter_car_sim.scenario import ROAD_KINDS, load_scenario, road_from_mapping
from suspension_core.errors import ConfigError
from suspension_core.profiles import half_cosine_ramp

REPO = Path(__file__).resolve().parents[3]


def test_step_is_ideal_at_its_time_and_optionally_smoothed():
    road = StepRoad(time_s=5.0, height_m=-0.04)
    assert isinstance(road, RoadProfile)
    assert road.height_m(4.999999) == 0.0 and road.height_m(5.0) == -0.04 and road.height_m(9.0) == -0.04
    assert road.height_m(5000 * 1e-3) == -0.04      # the sample at k = 5000 sees the step
    smooth = StepRoad(time_s=1.0, height_m=0.02, rise_time_s=0.1)
    assert smooth.height_m(1.05) == pytest.approx(0.01)
    assert smooth.velocity_m_s(1.05) == pytest.approx(0.02 * 0.5 * math.pi / 0.1)
    assert smooth.height_m(1.2) == 0.02


def test_half_cosine_ramp_is_smooth_from_0_to_1():
    assert half_cosine_ramp(0.99, 1.0, 2.0) == 0.0 and half_cosine_ramp(1.0, 1.0, 2.0) == 0.0
    assert half_cosine_ramp(2.0, 1.0, 2.0) == pytest.approx(0.5) and half_cosine_ramp(3.0, 1.0, 2.0) == 1.0
    assert half_cosine_ramp(1.5, 1.0, 2.0) == pytest.approx(0.5 * (1.0 - math.cos(math.pi / 4)))
    assert half_cosine_ramp(1.0, 1.0, 0.0) == 0.0 and half_cosine_ramp(1.0 + 1e-9, 1.0, 0.0) == 1.0


def test_flat_road_and_sum_of_roads():
    flat = FlatRoad(0.02)
    assert isinstance(flat, RoadProfile) and flat.height_m(3.0) == 0.02 and flat.velocity_m_s(3.0) == 0.0
    sine = SineRoad(amplitude_m=0.01, frequency_hz=2.0, start_time_s=0.0)
    step = StepRoad(time_s=1.0, height_m=-0.04, rise_time_s=0.1)
    total = SumRoad([sine, step, flat])
    assert isinstance(total, RoadProfile) and total.kind == "sum"
    for t in (0.3, 1.05, 2.2):
        assert total.height_m(t) == pytest.approx(sine.height_m(t) + step.height_m(t) + 0.02, abs=1e-15)
        assert total.velocity_m_s(t) == pytest.approx(sine.velocity_m_s(t) + step.velocity_m_s(t), rel=1e-9)
    with pytest.raises(ValueError, match="at least one road"):
        SumRoad([])


def test_cruise_pothole_is_an_iso8608_class_b_road_with_a_step_at_10_s():
    scenario = load_scenario(REPO / "config" / "scenarios" / "cruise_pothole.yaml")
    assert scenario.duration_s == 20.0 and scenario.road.kind == "sum" and scenario.payload is None
    iso, step = scenario.road.roads
    assert isinstance(iso, Iso8608Road) and iso.road_class == "B" and iso.speed_m_s == 20.0
    assert isinstance(step, StepRoad) and step.time_s == 10.0 and step.step_height_m == -0.04
    t = np.arange(0.0, 20.0 + 5e-4, 1e-3)
    z = scenario.road.heights_m(t)
    np.testing.assert_array_equal(z, iso.heights_m(t) + step.heights_m(t))
    assert z[0] == 0.0 and 0.002 < np.std(z[t < 10.0]) < 0.02   # a class B road: millimetres
    jump = z[10000] - z[9999]                                  # the sample at t = 10 s sees the step
    assert jump == pytest.approx(-0.04 + iso.height_m(10.0) - iso.height_m(9.999), abs=1e-12)
    assert jump < -0.035


def test_bump_and_pothole_shapes():
    bump = BumpRoad(height_m=0.05, length_m=1.0, speed_m_s=10.0, start_time_s=1.0)   # 0.1 s long
    assert bump.height_m(0.99) == 0.0 and bump.height_m(1.05) == pytest.approx(0.05) and bump.height_m(1.11) == 0.0
    t = np.linspace(0.9, 1.2, 3001)
    z = bump.heights_m(t)
    max_rate = 0.05 / 2 * 2 * math.pi / 0.1                  # h/2 * 2 pi / T: smooth, no jump
    assert np.max(np.abs(np.diff(z))) / 1e-4 <= max_rate * 1.001
    assert bump.velocity_m_s(1.025) == pytest.approx((bump.height_m(1.025 + 1e-6) - bump.height_m(1.025 - 1e-6)) / 2e-6,
                                                     rel=1e-4)
    hole = PotholeRoad(depth_m=0.05, length_m=0.6, edge_length_m=0.1, speed_m_s=10.0, start_time_s=1.0)
    assert hole.height_m(1.03) == -0.05 and hole.height_m(1.005) == pytest.approx(-0.025)
    assert hole.height_m(0.99) == 0.0 and hole.height_m(1.07) == 0.0
    assert min(hole.heights_m(np.linspace(1.0, 1.06, 601))) == pytest.approx(-0.05)


def test_sine_and_chirp():
    sine = SineRoad(amplitude_m=0.01, frequency_hz=2.0, start_time_s=1.0)
    assert sine.height_m(0.5) == 0.0 and sine.height_m(1.125) == pytest.approx(0.01)
    faded = SineRoad(amplitude_m=0.01, frequency_hz=2.0, start_time_s=1.0, fade_in_s=1.0)
    assert abs(faded.height_m(1.125)) < 0.01 * 0.05 and faded.height_m(3.125) == pytest.approx(0.01)
    for sweep in ("linear", "logarithmic"):
        chirp = ChirpRoad(amplitude_m=0.005, start_frequency_hz=1.0, end_frequency_hz=16.0, sweep_duration_s=8.0,
                          start_time_s=0.0, sweep=sweep)
        assert chirp.frequency_hz(0.0) == pytest.approx(1.0) and chirp.frequency_hz(8.0) == pytest.approx(16.0)
        # Instantaneous frequency = phase slope / 2 pi.
        for tau in (1.0, 4.0, 7.0):
            slope = (chirp.phase_rad(tau + 1e-6) - chirp.phase_rad(tau - 1e-6)) / 2e-6 / (2 * math.pi)
            assert slope == pytest.approx(chirp.frequency_hz(tau), rel=1e-6)
        assert max(abs(chirp.heights_m(np.linspace(0, 8, 8001)))) == pytest.approx(0.005, rel=1e-3)
    log = ChirpRoad(start_frequency_hz=1.0, end_frequency_hz=16.0, sweep_duration_s=8.0, start_time_s=0.0,
                    sweep="logarithmic")
    assert log.frequency_hz(4.0) == pytest.approx(4.0)     # geometric middle


def test_iso8608_nominal_class_values_not_the_upper_bounds():
    assert iso8608_gd_n0_m3("A") == 16e-6 and iso8608_gd_n0_m3("C") == 256e-6 and iso8608_gd_n0_m3("H") == 262144e-6
    values = [ISO8608_GD_N0_M3[c] for c in "ABCDEFGH"]
    assert all(b / a == 4.0 for a, b in zip(values, values[1:]))
    with pytest.raises(ValueError):
        iso8608_gd_n0_m3("Z")


@pytest.mark.parametrize("road_class", ["A", "C", "E"])
def test_iso8608_psd_level_matches_class_within_10_percent(road_class):
    """Welch PSD of a 2 km profile, Gd(n) (n/n0)^2 averaged over 0.05..2 cycles/m, within 10 % of Gd(n0).

    The class bounds are a factor 2 away, so a generator using them would fail.
    """
    spacing = 0.05
    z = iso8608_profile_m(road_class, 2000.0, spacing, seed=3, n_min_cycles_m=0.011, n_max_cycles_m=2.83)
    n, gd = signal.welch(z, fs=1.0 / spacing, nperseg=4096)   # one-sided PSD [m^2 / (cycles/m)]
    band = (n >= 0.05) & (n <= 2.0)
    level = np.mean(gd[band] * (n[band] / 0.1) ** 2)
    assert level == pytest.approx(ISO8608_GD_N0_M3[road_class], rel=0.10)
    # Variance = integral of the PSD over the generated band.
    expected_var = ISO8608_GD_N0_M3[road_class] * 0.1 ** 2 * (1 / 0.011 - 1 / 2.83)
    assert np.var(z) == pytest.approx(expected_var, rel=0.15)


def test_iso8608_road_in_time_is_seeded_faded_and_speed_scaled():
    a = Iso8608Road("C", speed_m_s=20.0, seed=7, length_m=200.0, fade_in_s=1.0)
    b = Iso8608Road("C", speed_m_s=20.0, seed=7, length_m=200.0, fade_in_s=1.0)
    c = Iso8608Road("C", speed_m_s=20.0, seed=8, length_m=200.0, fade_in_s=1.0)
    t = np.arange(0.0, 5.0, 1e-3)
    za, zb, zc = a.heights_m(t), b.heights_m(t), c.heights_m(t)
    assert np.array_equal(za, zb) and not np.allclose(za, zc)
    assert za[0] == 0.0 and abs(za[10]) < 1e-4              # starts at rest
    # Distance = speed * time: the height at t equals the profile at x = v t (after the fade).
    x_index = int(round(3.0 * 20.0 / a.spacing_m))
    assert a.height_m(3.0) == pytest.approx(a.profile_m[x_index], abs=1e-12)
    t_mid = (x_index + 0.5) * a.spacing_m / 20.0              # inside one grid segment
    assert a.velocity_m_s(t_mid) == pytest.approx(
        (a.profile_m[x_index + 1] - a.profile_m[x_index]) / a.spacing_m * 20.0, rel=1e-3)


def test_csv_road_time_and_distance(tmp_path):
    f = tmp_path / "p.csv"
    f.write_text("# comment\ntime_s,height_m\n0.0,0.0\n1.0,0.02\n2.0,0.0\n")
    road = CsvRoad(f)
    assert road.height_m(0.5) == pytest.approx(0.01) and road.height_m(5.0) == 0.0 and road.height_m(-1.0) == 0.0
    assert road.velocity_m_s(0.5) == pytest.approx(0.02)
    g = tmp_path / "d.csv"
    g.write_text("distance_m,height_m\n0.0,0.0\n10.0,0.05\n")
    road = CsvRoad(g, speed_m_s=5.0, start_time_s=1.0)
    assert road.height_m(2.0) == pytest.approx(0.025) and road.height_m(3.0) == pytest.approx(0.05)


@pytest.mark.parametrize("text, field", [
    ("height_m,time_s\n0,0\n1,1\n", "<header>"),
    ("time_s,height_m\n0,0\n0,1\n", "row 3"),
    ("time_s,height_m\n0,0\n1,abc\n", "row 3"),
    ("time_s,height_m\n0,0\n1,nan\n", "row 3"),
    ("time_s,height_m\n0,0\n", "<rows>"),
])
def test_csv_errors_name_file_and_row(tmp_path, text, field):
    f = tmp_path / "bad.csv"
    f.write_text(text)
    with pytest.raises(ConfigError) as info:
        CsvRoad(f)
    assert info.value.field == field and str(f) in str(info.value)


def test_every_shipped_scenario_loads():
    files = sorted((REPO / "config" / "scenarios").glob("*.yaml"))
    kinds = set()
    for path in files:
        scenario = load_scenario(path)
        assert scenario.duration_s > 0 and scenario.road.height_m(0.0) == 0.0
        kinds.add(scenario.road.kind)
    assert kinds == {"flat", "step", "bump", "pothole", "sine", "chirp", "iso8608", "csv", "sum"} == set(ROAD_KINDS)
    ref = load_scenario(REPO / "config" / "scenarios" / "step_reference.yaml")
    assert ref.duration_s == 10.0 and ref.road.height_m(5.0) == -0.04 and ref.road.height_m(4.999) == 0.0


@pytest.mark.parametrize("road, field, problem", [
    ({"type": "cobbles"}, "scenario.road.type", "expected one of"),
    ({"type": "step", "height": -0.04}, "scenario.road.height", "unknown field"),
    ({"type": "step", "height_m": "deep"}, "scenario.road.height_m", "finite number"),
    ({"type": "bump", "speed_m_s": 0}, "scenario.road.speed_m_s", "> 0"),
    ({"type": "pothole", "length_m": 0.1, "edge_length_m": 0.1}, "scenario.road.edge_length_m", "longer"),
    ({"type": "iso8608"}, "scenario.road.road_class", "required"),
    ({"type": "iso8608", "road_class": "Q"}, "scenario.road.road_class", "expected one of"),
    ({"type": "iso8608", "road_class": "C", "spacing_m": 0.5}, "scenario.road.spacing_m", "too coarse"),
    ({"type": "chirp", "sweep": "cubic"}, "scenario.road.sweep", "expected one of"),
    ({"type": "csv", "file": "missing.csv"}, "scenario.road.file", "file not found"),
    ({"type": "flat", "height_m": None, "slope": 0.1}, "scenario.road.slope", "unknown field"),
    ({"type": "sum"}, "scenario.road.roads", "required"),
    ({"type": "sum", "roads": []}, "scenario.road.roads", "non-empty list"),
    ({"type": "sum", "roads": {"type": "step"}}, "scenario.road.roads", "non-empty list"),
    ({"type": "sum", "roads": [{"type": "flat"}, {"type": "step", "height_m": "deep"}]},
     "scenario.road.roads[1].height_m", "finite number"),
    ({"type": "sum", "roads": [{"type": "step"}, {"height_m": 0.1}]}, "scenario.road.roads[1].type", "required"),
    ({"type": "sum", "roads": [{"type": "step"}, 3]}, "scenario.road.roads[1]", "expected a mapping"),
    ({"type": "sum", "roads": [{"type": "sum", "roads": [{"type": "bump", "speed_m_s": 0}]}]},
     "scenario.road.roads[0].roads[0].speed_m_s", "> 0"),
])
def test_scenario_errors_name_file_and_field(tmp_path, road, field, problem):
    import yaml

    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump({"scenario": {"duration_s": 1.0, "road": road}}))
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    assert info.value.field == field and problem in info.value.problem and str(path) in str(info.value)


def test_scenario_structure_errors(tmp_path):
    path = tmp_path / "s.yaml"
    for text, field in (("other: 1\n", "scenario"), ("scenario: {road: {type: step}}\n", "scenario.duration_s"),
                        ("scenario: {duration_s: 1}\n", "scenario.road"),
                        ("scenario: {duration_s: 1, road: {type: step}, extra: 2}\n", "scenario.extra"),
                        ("scenario: [\n", "<yaml>")):
        path.write_text(text)
        with pytest.raises(ConfigError) as info:
            load_scenario(path)
        assert info.value.field == field


def test_a_road_kind_registered_by_name_is_built_and_named_in_errors(monkeypatch):
    from quarter_car_sim import scenario as scenario_module

    monkeypatch.setattr(scenario_module, "ROAD_KINDS", dict(ROAD_KINDS))
    scenario_module.road_kind("kerb")(lambda f, base_dirs: StepRoad(time_s=f.number("time_s"), height_m=0.1))
    road = road_from_mapping({"type": "kerb", "time_s": 2.0})
    assert isinstance(road, StepRoad) and road.height_m(2.0) == 0.1
    with pytest.raises(ConfigError) as info:
        road_from_mapping({"type": "kerb", "time_s": 2.0, "width_m": 1.0})
    assert info.value.field == "scenario.road.width_m"
    with pytest.raises(ConfigError) as info:
        road_from_mapping({"type": "curb"})
    assert info.value.field == "scenario.road.type" and "kerb" in info.value.problem


def test_csv_path_resolved_next_to_the_scenario(tmp_path):
    (tmp_path / "p.csv").write_text("time_s,height_m\n0,0\n1,0.01\n")
    (tmp_path / "s.yaml").write_text("scenario: {duration_s: 1, road: {type: csv, file: p.csv}}\n")
    assert load_scenario(tmp_path / "s.yaml").road.height_m(1.0) == 0.01
    road = road_from_mapping({"type": "csv", "file": "p.csv"}, base_dirs=[tmp_path])
    assert road.height_m(0.5) == pytest.approx(0.005)


def test_resolve_path_tries_base_dirs_cwd_then_suspension_root(tmp_path, monkeypatch):
    from suspension_core.paths import resolve_path

    root = tmp_path / "repo"
    (root / "config").mkdir(parents=True)
    (root / "config" / "a.yaml").write_text("x: 1\n")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    monkeypatch.setenv("SUSPENSION_ROOT", str(root))
    assert resolve_path("config/a.yaml") == (root / "config" / "a.yaml").resolve()
    (elsewhere / "config").mkdir()
    (elsewhere / "config" / "a.yaml").write_text("x: 2\n")
    assert resolve_path("config/a.yaml") == (elsewhere / "config" / "a.yaml").resolve()   # cwd first
    with pytest.raises(ConfigError) as info:
        resolve_path("config/none.yaml", source="p.yaml", field="scenario_file")
    assert info.value.field == "scenario_file" and str(root) in info.value.problem
