"""The criterion grid on the sweep engine: the same numbers on 1 and 2 workers, failed points listed."""
from __future__ import annotations

import numpy as np

from suspension_control.design.criterion import grid_study, passive_terms
from suspension_control.design.skyhook import skyhook_point
from suspension_control.design.study import lti_grid


def skyhook_or_refuse(alpha: float, c_sky_n_s_per_m: float, vehicle) -> tuple:
    """Skyhook's point function, refusing alpha = 0.5 (a point whose design fails)."""
    if alpha == 0.5:
        raise RuntimeError("refused\nat alpha 0.5")
    return skyhook_point(alpha, c_sky_n_s_per_m, vehicle)


def test_lti_grid_on_one_and_two_workers_is_identical_element_for_element(vehicle, weights_kn) -> None:
    rho1, rho2 = np.array([0.2, 0.6]), np.array([0.3, 0.7, 1.0])
    one = lti_grid(vehicle, weights_kn, rho1, rho2, gamma_relaxation=0.02, workers=1, progress=False)
    two = lti_grid(vehicle, weights_kn, rho1, rho2, gamma_relaxation=0.02, workers=2, progress=False)
    assert one.terms.shape == (2, 3, 4) and np.all(np.isfinite(one.terms)) and not one.errors
    assert np.array_equal(one.terms, two.terms)
    assert sorted(one.extra) == sorted(two.extra) == ["gamma", "gamma_floor", "gamma_optimal",
                                                      "max_controller_pole_rad_s"]
    for key in one.extra:
        assert np.array_equal(one.extra[key], two.extra[key]), key


def test_a_failed_point_is_nan_and_listed_the_others_computed(vehicle) -> None:
    alphas, cs = np.array([0.0, 0.5, 1.0]), np.array([1000.0, 3000.0])
    study = grid_study(skyhook_or_refuse, (vehicle,), ("alpha", "c"), alphas, cs, passive_terms(vehicle),
                       workers=2, progress=False)
    assert np.all(np.isnan(study.terms[1])) and np.all(np.isfinite(study.terms[[0, 2]]))
    assert study.errors == ["alpha=0.5, c=1000: RuntimeError: refused at alpha 0.5",
                            "alpha=0.5, c=3000: RuntimeError: refused at alpha 0.5"]
