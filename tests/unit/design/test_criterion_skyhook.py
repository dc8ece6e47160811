"""Criterion integrals, the passive baseline, the Skyhook law and the discretization check."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from suspension_control.design.criterion import (V_COMFORT, band_integral, criterion_terms, grid_study,
                                                 normalized_criterion, passive_terms)
from suspension_control.design.discretization_check import compare
from suspension_control.design.skyhook import skyhook_loop, skyhook_point
from suspension_core.controller_file import load_vertex_controllers
from suspension_core.linear_models import passive_loop
from suspension_core.skyhook import skyhook_force
from suspension_core.state_space import StateSpace

SHIPPED = Path(__file__).resolve().parents[3] / "config" / "controllers"


def test_band_integral_of_a_first_order_lag() -> None:
    # |1/(1 + j f/fc)|^2 integrates to fc * atan(f/fc).
    fc = 2.0
    w = 2 * np.pi * fc
    lag = StateSpace(np.array([[-w]]), np.array([[w]]), np.ones((4, 1)), np.zeros((4, 1)))
    assert band_integral(lag, "z_s", 0.0, 5.0) == pytest.approx(np.sqrt(fc * np.arctan(5.0 / fc)), rel=1e-5)


def test_passive_baseline_and_static_gains(vehicle) -> None:
    terms = passive_terms(vehicle)
    assert terms.shape == (4,) and np.all(terms > 0)
    loop = passive_loop(vehicle)
    dc = -loop.C @ np.linalg.solve(loop.A, loop.B) + loop.D
    assert dc[:, 0] == pytest.approx([1.0, 0.0, 0.0, 1.0], abs=1e-12)  # z_s = z_us = z_r at rest


def test_skyhook_law_and_loop(vehicle) -> None:
    assert skyhook_force(0.1, 0.0, 1.0, 2000.0) == pytest.approx(-200.0)
    assert skyhook_force(0.0, 0.1, 0.0, 2000.0) == pytest.approx(-200.0)
    # alpha = 0 with c_sky = c is exactly the passive car.
    assert criterion_terms(skyhook_loop(vehicle, 0.0, vehicle.damping_n_s_m)) == pytest.approx(
        passive_terms(vehicle), rel=1e-9)


def test_grid_study_on_two_processes_matches_serial(vehicle) -> None:
    alphas, cs = np.array([0.0, 0.5, 1.0]), np.array([1000.0, 3000.0])
    serial = grid_study(skyhook_point, (vehicle,), ("alpha", "c"), alphas, cs, passive_terms(vehicle), workers=1,
                        progress=False)
    parallel = grid_study(skyhook_point, (vehicle,), ("alpha", "c"), alphas, cs, passive_terms(vehicle), workers=2,
                          progress=False)
    assert np.array_equal(serial.terms, parallel.terms)
    j = normalized_criterion(serial.terms, V_COMFORT)
    assert j.shape == (3, 2) and np.nanmax(j) <= sum(V_COMFORT) + 1e-12


def test_discretization_changes_the_closed_loop_little() -> None:
    lpv = load_vertex_controllers(SHIPPED / "lpv.yaml")
    result = compare(lpv, np.linspace(0.1, 0.9, 5))
    for scheme in ("blend_discrete", "discretize_blend"):
        assert result["max_spectral_radius"][scheme] < 1.0
        assert max(result["max_term_change"][scheme].values()) < 0.02
