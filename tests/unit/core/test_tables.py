"""Suspension tables: the shipped curves, interpolation, and bad files named by field."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from suspension_core.errors import ConfigError
from suspension_core.tables import load_suspension_tables, scalar_curve
from suspension_core.vehicle import VehicleParameters

SHIPPED = Path(__file__).resolve().parents[3] / "config" / "vehicle" / "suspension_tables.yaml"


@pytest.fixture
def tables():
    return load_suspension_tables(SHIPPED)


def test_shipped_slopes_at_zero_equal_k_and_c(tables) -> None:
    vehicle = VehicleParameters()
    assert tables.spring_stiffness_at_zero_n_m() == pytest.approx(vehicle.spring_stiffness_n_m, rel=1e-9)
    assert tables.damping_at_zero_n_s_m() == pytest.approx(vehicle.damping_n_s_m, rel=1e-9)
    # Numerical derivative on both sides of 0 too.
    h = 1e-4
    assert (tables.spring_force_n(h) - tables.spring_force_n(-h)) / (2 * h) == pytest.approx(29500.0)
    assert (tables.damper_force_n(h) - tables.damper_force_n(-h)) / (2 * h) == pytest.approx(1500.0)
    tables.check_matches_vehicle(vehicle)
    assert (tables.travel_min_m, tables.travel_max_m) == (vehicle.deflection_min_m, vehicle.deflection_max_m)


def test_spring_is_progressive_towards_both_bounds(tables) -> None:
    def slope(x: float) -> float:
        return (tables.spring_force_n(x + 1e-4) - tables.spring_force_n(x - 1e-4)) / 2e-4
    assert slope(-0.089) > 5 * 29500.0 and slope(0.049) > 5 * 29500.0
    assert slope(-0.075) > slope(-0.065) > slope(-0.03) * 0.999
    assert slope(0.045) > slope(0.035) > slope(0.01) * 0.999


def test_damper_is_asymmetric_with_a_knee(tables) -> None:
    for v in (0.2, 0.5, 1.0):
        assert tables.damper_force_n(v) > -tables.damper_force_n(-v) > 0.0
    # Knee: the high-speed slope is below the low-speed slope on both sides.
    high_rebound = tables.damper_force_n(1.0) - tables.damper_force_n(0.9)
    high_compression = tables.damper_force_n(-0.9) - tables.damper_force_n(-1.0)
    assert 0.0 < high_compression / 0.1 < 1500.0 and 0.0 < high_rebound / 0.1 < 1500.0
    v = np.linspace(-3.0, 3.0, 601)
    assert np.all(tables.damper_force_n(v) * v >= 0.0)


def test_vectorized_interpolation_and_linear_extrapolation(tables) -> None:
    x = np.array([[-0.01, 0.0], [0.01, 0.025]])
    f = tables.spring_force_n(x)
    assert f.shape == (2, 2)
    np.testing.assert_allclose(f, 29500.0 * x)
    assert isinstance(tables.spring_force_n(0.01), float)
    # Beyond the last point: extended with the last segment's slope.
    xs, fs = tables.spring_deflection_m, tables.spring_force_table_n
    end_slope = (fs[-1] - fs[-2]) / (xs[-1] - xs[-2])
    assert tables.spring_force_n(xs[-1] + 0.01) == pytest.approx(fs[-1] + 0.01 * end_slope)
    rs, gs = tables.damper_rate_m_s, tables.damper_force_table_n
    start_slope = (gs[1] - gs[0]) / (rs[1] - rs[0])
    assert tables.damper_force_n(rs[0] - 0.5) == pytest.approx(gs[0] - 0.5 * start_slope)


def _write(tmp_path: Path, mutate) -> Path:
    data = yaml.safe_load(SHIPPED.read_text())
    mutate(data["suspension_tables"])
    path = tmp_path / "tables.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def _set(block: str, key: str, index: int, value: float):
    def mutate(t: dict) -> None:
        t[block][key][index] = value
    return mutate


@pytest.mark.parametrize(
    "mutate, field, words",
    [
        (_set("spring", "force_n", 3, -12000.0), "suspension_tables.spring.force_n", "monotonic"),
        (_set("damper", "force_n", 9, -10.0), "suspension_tables.damper.force_n", "adds energy"),
        (_set("damper", "force_n", 0, -700.0), "suspension_tables.damper.force_n", "extrapolated"),
        (_set("spring", "deflection_m", 5, -0.09), "suspension_tables.spring.deflection_m", "sorted"),
        (_set("damper", "rate_m_s", 2, -1.2), "suspension_tables.damper.rate_m_s", "sorted"),
        (lambda t: t.update(travel_min_m=-0.2), "suspension_tables.travel_min_m", "outside the spring table"),
        (lambda t: t.update(travel_max_m=0.5), "suspension_tables.travel_max_m", "outside the spring table"),
        (lambda t: t.update(travel_max_m=-0.01), "suspension_tables.travel_min_m", "travel bounds"),
        (lambda t: t["spring"]["force_n"].pop(), "suspension_tables.spring.force_n", "has 21 values"),
        (_set("spring", "force_n", 12, 10.0), "suspension_tables.spring.force_n", "must be 0"),
        (_set("spring", "force_n", 2, "a lot"), "suspension_tables.spring.force_n[2]", "finite number"),
        (lambda t: t.pop("damper"), "suspension_tables.damper", "expected a mapping"),
        (lambda t: t.update(sprung=1), "suspension_tables.sprung", "unknown field"),
    ],
)
def test_bad_tables_name_file_and_field(tmp_path: Path, mutate, field: str, words: str) -> None:
    path = _write(tmp_path, mutate)
    with pytest.raises(ConfigError) as err:
        load_suspension_tables(path)
    assert err.value.field == field
    assert words in str(err.value) and str(path) in str(err.value)


def test_missing_block_and_mismatched_vehicle(tmp_path: Path, tables) -> None:
    path = tmp_path / "empty.yaml"
    path.write_text("other: 1\n")
    with pytest.raises(ConfigError, match="suspension_tables"):
        load_suspension_tables(path)
    with pytest.raises(ConfigError) as err:
        tables.check_matches_vehicle(VehicleParameters(damping_n_s_m=3000.0))
    assert err.value.field == "suspension_tables.damper.force_n"


def test_scalar_curve_equals_the_vectorized_form(tables) -> None:
    # The plain-float curve both backends step with (beyond both ends: linear extrapolation too).
    spring = scalar_curve(tables.spring_deflection_m, tables.spring_force_table_n)
    damper = scalar_curve(tables.damper_rate_m_s, tables.damper_force_table_n)
    x = np.linspace(-0.3, 0.3, 6001)
    v = np.linspace(-3.0, 3.0, 6001)
    np.testing.assert_allclose([spring(float(a)) for a in x], tables.spring_force_n(x), rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose([damper(float(a)) for a in v], tables.damper_force_n(v), rtol=1e-12, atol=1e-9)
