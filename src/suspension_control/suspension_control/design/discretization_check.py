"""How much the 1 kHz discretization changes the closed loop (docs/design.md, "Discretization").

Compares, on the nominal car sampled at T (ZOH plant), the continuous design with

* ``blend_discrete``: the runtime scheme, blend the discretized vertex matrices, and
* ``discretize_blend``: discretize the blended continuous controller at each rho,

by the I terms of the criterion and the worst relative change of the frequency
response of each output over 0.1-30 Hz. Plain numpy, no ROS.
"""
from __future__ import annotations

import numpy as np

from suspension_core.controller_file import VertexControllerSet
from suspension_core.discretize import discretize, sampled_loop, spectral_radius
from suspension_core.linear_models import ActuatorLag, actuated_car, controller_loop, measured_rows
from suspension_core.state_space import StateSpace

from .criterion import TERM_NAMES, criterion_terms
from .hinf_norm import frequency_response


def discrete_frequency_response(loop: StateSpace, sample_time_s: float, f_hz: np.ndarray) -> np.ndarray:
    """``G(exp(j 2 pi f T))`` of a discrete loop, shape ``(len(f), n_out, n_in)``."""
    z = np.exp(1j * 2 * np.pi * f_hz * sample_time_s)
    n = loop.A.shape[0]
    return np.array([loop.C @ np.linalg.solve(zk * np.eye(n) - loop.A, loop.B) + loop.D for zk in z])


def compare(controllers: VertexControllerSet, rho_values: np.ndarray, delay_samples: int = 0) -> dict:
    """Worst-case differences over ``rho_values`` between continuous and discrete loops.

    Works for any of the file's ``inputs``: the continuous loop with
    :func:`~suspension_core.linear_models.controller_loop`, the sampled one with
    :func:`~suspension_core.discretize.sampled_loop` on the same measured rows.
    """
    vehicle = controllers.vehicle()
    T = controllers.sample_time_s
    # The actuator the file was designed for (its lag sampled with the car, ZOH), if any.
    actuator = ActuatorLag.from_metadata(controllers.metadata)
    car = actuated_car(vehicle, controllers.c0_n_s_per_m, actuator)
    # The sampled loop reads an acceleration input as the plant produces it, under the force
    # of the previous sample (discretize.sampled_loop); the continuous one, instantaneously.
    rows = measured_rows(controllers.inputs)
    f = np.linspace(0.1, 30.0, 600)
    out = {"max_rel_response_change": {}, "max_spectral_radius": {}, "max_term_change": {}}
    # Direct comparison of the two schemes: the controllers' own frequency responses.
    worst_scheme = 0.0
    for rho in rho_values:
        point = [rho] if controllers.n_params else []
        kbd = controllers.blended(point, form="discrete")
        kdb = discretize(controllers.blended(point, form="continuous"), T, controllers.discretization)
        ga, gb = discrete_frequency_response(kbd, T, f), discrete_frequency_response(kdb, T, f)
        # Per input (the inputs have different units), relative to that input's largest gain.
        per_input = np.max(np.abs(ga - gb), axis=(0, 1)) / np.maximum(np.max(np.abs(gb), axis=(0, 1)), 1e-300)
        worst_scheme = max(worst_scheme, float(np.max(per_input)))
    out["max_rel_controller_difference_between_schemes"] = worst_scheme
    for scheme in ("blend_discrete", "discretize_blend"):
        worst_resp, worst_radius, worst_terms = 0.0, 0.0, np.zeros(4)
        for rho in rho_values:
            point = [rho] if controllers.n_params else []
            kc = controllers.blended(point, form="continuous")
            if scheme == "blend_discrete":
                kd = controllers.blended(point, form="discrete")
            else:
                kd = discretize(kc, T, controllers.discretization)
            loop_c = controller_loop(vehicle, kc, controllers.c0_n_s_per_m, controllers.inputs, actuator)
            loop_d = sampled_loop(car, kd, T, rows, delay_samples=delay_samples)
            worst_radius = max(worst_radius, spectral_radius(loop_d.A))
            gc = np.abs(frequency_response(loop_c, 2 * np.pi * f)[:, :, 0])
            gd = np.abs(discrete_frequency_response(loop_d, T, f)[:, :, 0])
            worst_resp = max(worst_resp, float(np.max(np.abs(gd - gc) / np.maximum(gc, 1e-12))))
            # I terms of the discrete loop on the same frequency grid as the criterion.
            terms_c = criterion_terms(loop_c)
            terms_d = _discrete_terms(loop_d, T)
            worst_terms = np.maximum(worst_terms, np.abs(terms_d / terms_c - 1.0))
        out["max_rel_response_change"][scheme] = worst_resp
        out["max_spectral_radius"][scheme] = worst_radius
        out["max_term_change"][scheme] = {n: float(x) for n, x in zip(TERM_NAMES, worst_terms)}
    return out


def _discrete_terms(loop_d: StateSpace, T: float) -> np.ndarray:
    from suspension_core.linear_models import OUTPUT_NAMES

    from .criterion import FREQUENCY_STEP_HZ, TERMS

    values = []
    for _, output, lo, hi in TERMS:
        f = np.linspace(lo, hi, int(np.ceil((hi - lo) / FREQUENCY_STEP_HZ / 4)) + 1)
        row = OUTPUT_NAMES.index(output)
        g = discrete_frequency_response(StateSpace(loop_d.A, loop_d.B, loop_d.C[row:row + 1], loop_d.D[row:row + 1]),
                                        T, f)
        values.append(float(np.sqrt(np.trapezoid(np.abs(g[:, 0, 0]) ** 2, f))))
    return np.array(values)
