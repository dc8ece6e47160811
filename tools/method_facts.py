"""Print the numerical facts of docs/method.md Section 8, computed now by the project's code.

    source ros2_ws/env.sh && python tools/method_facts.py        # about half a minute

Each block names the statement of docs/method.md it reproduces:

1. the unit convention of the weights decides whether the design acts at all (the method's
   plant, deflection measured alone, at the comfort vertex rho = (0.9, 0.1), max-margin
   choice at 2 % above the minimal gamma): gamma, the gamma floor, the four criterion terms
   over the passive car's and the static stiffness over the spring's, per convention;
2. a reported gamma is not to be trusted: python-control's ``hinfsyn`` on the same plant,
   its reported gamma beside the H-infinity norm of the closed loop its controller gives;
3. the minimal-gamma floor: minimal gamma over ``10 rho1 W_zr`` at a few points, for the
   shipped measurement structure (``config/design/lti_comfort.yaml``);
4. the static stiffness of the shipped structure at the same points;
5. the discretization of the shipped controller files (``config/controllers/*.yaml``): the
   sampled loop against the continuous one for Tustin, Tustin with the force one sample
   late, and ZOH; for the LPV file, blending the discrete vertices against discretizing
   the blend.
"""
from __future__ import annotations

import sys
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np

from suspension_control.design.criterion import controller_terms, passive_terms
from suspension_control.design.design_config import load_design
from suspension_control.design.discretization_check import compare
from suspension_control.design.hinf_norm import hinf_norm
from suspension_control.design.lmi import closed_loop, synthesize_lti
from suspension_control.design.static_load import static_stiffness_n_m
from suspension_control.design.study import gamma_floor
from suspension_control.design.weights import SensorModel, UnitConvention, generalized_plant, implemented_controller
from suspension_core.controller_file import load_vertex_controllers
from suspension_core.discretize import discretize
from suspension_core.state_space import StateSpace

ROOT = Path(__file__).resolve().parents[1]
COMFORT_VERTEX = (0.9, 0.1)
FLOOR_POINTS = ((0.9, 0.1), (0.6, 0.1), (0.2, 0.2), (0.5, 0.5), (0.75, 1.0), (0.1, 1.0))


def _terms(values: np.ndarray) -> str:
    return ", ".join(f"{x:.3f}" for x in values)


def unit_conventions(spec) -> None:
    vehicle, passive = spec.vehicle, passive_terms(spec.vehicle)
    print("1. Unit convention (method's plant: z_def alone; rho = (0.9, 0.1); relaxation 0.02)")
    print("   convention  gamma    floor    acc, z_s, z_us, z_def over passive   static stiffness / k")
    for length, force in (("m", "N"), ("cm", "N"), ("m", "kN")):
        weights = replace(spec.weights, units=UnitConvention(length, force))
        result = synthesize_lti(generalized_plant(vehicle, weights, *COMFORT_VERTEX), gamma_relaxation=0.02)
        controller = result.controllers[0]
        terms = controller_terms(vehicle, controller, vehicle.damping_n_s_m) / passive
        stiffness = static_stiffness_n_m(vehicle, controller, vehicle.damping_n_s_m) / vehicle.spring_stiffness_n_m
        print(f"   {length}/{force:<9} {result.gamma_optimal:.4f}   {gamma_floor(weights, COMFORT_VERTEX[0]):.4f}"
              f"   {_terms(terms):<36} {stiffness:.3f}")


def reported_gamma(spec) -> None:
    import control

    print("2. hinfsyn's reported gamma against the norm of its own closed loop (method's plant, rho = (0.9, 0.1))")
    for length, force in (("m", "N"), ("m", "kN")):
        weights = replace(spec.weights, units=UnitConvention(length, force))
        plant = generalized_plant(spec.vehicle, weights, *COMFORT_VERTEX)
        _, n_w, n_u, n_z, n_y = plant.sizes
        system = control.ss(plant.A, np.hstack([plant.B1, plant.B2]), np.vstack([plant.C1, plant.C2]),
                            np.block([[plant.D11, plant.D12], [plant.D21, plant.D22]]))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            k, _, gamma, _ = control.hinfsyn(system, n_y, n_u)
        loop = closed_loop(plant, StateSpace(k.A, k.B, k.C, k.D))
        norm = f"{hinf_norm(loop)[0]:.4f}" if loop.is_stable() else "unstable"
        lmi = synthesize_lti(plant).gamma
        print(f"   {length}/{force:<4} hinfsyn reports {gamma:.4f}, its closed loop has norm {norm};"
              f" LMI minimal gamma (verified) {lmi:.4f}")


def floor_and_stiffness(spec) -> None:
    sensors: SensorModel = spec.sensors
    print("3-4. Shipped structure (config/design/lti_comfort.yaml: washout, z_s'' measured; relaxation 0)")
    print("   (rho1, rho2)   gamma_opt / (10 rho1 W_zr)   static stiffness / k")
    for rho in FLOOR_POINTS:
        result = synthesize_lti(generalized_plant(spec.vehicle, spec.weights, *rho, sensors=sensors))
        controller = implemented_controller(result.controllers[0], sensors)
        stiffness = static_stiffness_n_m(spec.vehicle, controller, spec.vehicle.damping_n_s_m, sensors.inputs)
        print(f"   ({rho[0]:.2f}, {rho[1]:.2f})     {result.gamma_optimal / gamma_floor(spec.weights, rho[0]):.3f}"
              f"                        {stiffness / spec.vehicle.spring_stiffness_n_m:.4f}")


def discretization() -> None:
    print("5. Discretization at 1 ms, shipped files (sampled loop: ZOH plant and force; 0.1-30 Hz;"
          " LPV: 9 values of the parameter)")
    print("   file             scheme                      max rel. change of the 4 responses   max I-term change"
          "   spectral radius   blend of discrete vs discretized blend")
    for name in ("lpv", "lti_comfort", "lti_roadholding"):
        controllers = load_vertex_controllers(ROOT / "config" / "controllers" / f"{name}.yaml")
        rho = np.linspace(*controllers.bounds[0], 9) if controllers.n_params else np.zeros(1)
        zoh = replace(controllers, discretization="zoh", vertices=tuple(
            replace(v, discrete=discretize(v.continuous, controllers.sample_time_s, "zoh"))
            for v in controllers.vertices))
        for label, candidate, delay in (("tustin", controllers, 0), ("tustin, u one sample later", controllers, 1),
                                        ("zoh", zoh, 0)):
            result = compare(candidate, rho, delay_samples=delay)
            terms = result["max_term_change"]["blend_discrete"]
            worst = max(terms, key=terms.get)
            print(f"   {name:<16} {label:<27} {100 * result['max_rel_response_change']['blend_discrete']:5.1f} %"
                  f"                              {100 * terms[worst]:4.1f} % ({worst})"
                  f"   {result['max_spectral_radius']['blend_discrete']:.5f}"
                  f"           {result['max_rel_controller_difference_between_schemes']:.1e}")


def main() -> int:
    """Print the figures; exit 0."""
    spec = load_design(ROOT / "config" / "design" / "lti_comfort.yaml")
    method_spec = replace(spec, sensors=SensorModel())
    unit_conventions(method_spec)
    reported_gamma(method_spec)
    floor_and_stiffness(spec)
    discretization()
    return 0


if __name__ == "__main__":
    sys.exit(main())
