"""The semi-active closed-loop simulation and its equivalent-gain criterion terms (design.semi_active)."""
from __future__ import annotations

import numpy as np
import pytest

from suspension_control.design import semi_active as sa
from suspension_control.design.criterion import passive_terms
from suspension_control.runtime.configuration import build_controller
from suspension_core.damper import DamperMap
from suspension_core.vehicle import VehicleParameters

VEHICLE = VehicleParameters()
DT = 1e-3
WARMUP = int(sa.WARMUP_S / DT)


@pytest.fixture(scope="module")
def road() -> np.ndarray:
    return sa.white_road_m(100.0 + sa.WARMUP_S, DT, seed=2)


def test_the_road_is_flat_over_the_criterion_bands(road: np.ndarray) -> None:
    import scipy.signal

    f, psd = scipy.signal.welch(road, 1 / DT, nperseg=10000)
    level = np.mean(psd[(f > 0.2) & (f < 30.0)])
    # Flat: each 2 Hz band's mean within 20 % of the whole's (its estimate scatters by about 6 %).
    for low in np.arange(0.2, 30.0, 2.0):
        assert abs(np.mean(psd[(f >= low) & (f < low + 2.0)]) / level - 1.0) < 0.2, low
    assert np.mean(psd[(f > 45.0) & (f < 400.0)]) < 1e-6 * level


@pytest.mark.parametrize("response_time_s", [0.0, 0.01])
def test_a_passive_damper_as_a_semi_active_map_gives_the_passive_criterion_terms(road, response_time_s) -> None:
    """c_min = c_max = c: whatever the law, the car is the passive one; its terms within 1.5 % of the exact ones."""
    c = VEHICLE.damping_n_s_m
    damper = DamperMap.linear_map(c, c, response_time_s=response_time_s)
    terms = sa.run_strategy(sa.strategy_values("semi_skyhook_two_state"), road, WARMUP, VEHICLE, damper=damper)
    # The frequency domain (exact for the continuous car) against the 1 ms zero-order-hold simulation:
    # the accelerations' band sees the held damper force (+0.8 %), the others agree within 0.4 %.
    np.testing.assert_allclose(terms, passive_terms(VEHICLE), rtol=0.015)


def test_the_active_ideal_actuator_reproduces_an_lti_design(road) -> None:
    """The same simulation closes the loop of an LTI file on the ideal actuator: its frequency-domain terms."""
    from suspension_control.design.criterion import controller_terms
    from suspension_core.controller_file import load_vertex_controllers

    controllers = load_vertex_controllers("config/controllers/lti_comfort.yaml")
    exact = controller_terms(VEHICLE, controllers.vertices[0].continuous, controllers.c0_n_s_per_m,
                             controllers.inputs)
    terms = sa.run_strategy({"strategy": "lti", "controller_file": "config/controllers/lti_comfort.yaml"},
                            road, WARMUP, VEHICLE)
    np.testing.assert_allclose(terms, exact, rtol=0.03)


def test_a_semi_active_run_is_dissipative_inside_the_map_and_follows_the_command(road) -> None:
    setup = build_controller(sa.strategy_values("semi_sh_add"))
    damper = setup.strategy.damper
    run = sa.simulate(VEHICLE, setup.strategy, sa.simulation_settings(setup.settings), damper, road, WARMUP)
    assert run.failsafe_updates == 0
    assert np.all(run.force_n * run.rate_m_s <= 0.0) and np.all(run.expected_force_n * run.rate_m_s <= 0.0)
    moving = np.abs(run.rate_m_s) > 1e-3
    c = -run.force_n[moving] / run.rate_m_s[moving]
    assert c.min() >= 300.0 - 1e-6 and c.max() <= 4000.0 + 1e-6
    # The level follows the commanded one (two-state: 0 or 1) with the map's 10 ms first-order response.
    commanded = np.array([damper.level_for_force(f, v) for f, v in zip(run.expected_force_n, run.rate_m_s)])
    step = 1.0 - np.exp(-DT / damper.response_time_s)
    np.testing.assert_allclose((np.diff(run.level) / (commanded[1:] - run.level[:-1]))[moving[1:]
                               & (np.abs(commanded[1:] - run.level[:-1]) > 1e-3)], step, rtol=1e-9)
    # Without the response time the damper gives the expected force exactly.
    instant = DamperMap.linear_map(300.0, 4000.0)
    setup = build_controller(sa.strategy_values("semi_sh_add"))
    setup.strategy.damper = instant
    run = sa.simulate(VEHICLE, setup.strategy, sa.simulation_settings(setup.settings), instant, road[:20000], WARMUP)
    np.testing.assert_array_equal(run.force_n, run.expected_force_n)


def test_skyhook_laws_lower_the_body_band_below_the_passive_car(road) -> None:
    """Semi-active Skyhook damps the body mode: I_zs_0_5 below the passive car's, as in Savaresi et al. (2012)."""
    passive = passive_terms(VEHICLE)
    for name in ("semi_skyhook_two_state", "semi_skyhook_continuous", "semi_sh_add"):
        terms = sa.run_strategy(sa.strategy_values(name), road, WARMUP, VEHICLE)
        assert terms[1] < 0.8 * passive[1], (name, terms / passive)
    # ADD alone is the accelerations' law: I_zs_acc_4_30 below passive.
    add = sa.run_strategy(sa.strategy_values("semi_add"), road, WARMUP, VEHICLE)
    assert add[0] < 0.8 * passive[0]


def test_the_cli_refuses_a_short_run_in_one_line(capsys) -> None:
    assert sa.main(["--duration", "20"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--duration" in err
