"""``synthesize``: H-infinity synthesis of a design file into a vertex-controller file.

Example::

    synthesize config/design/lpv.yaml                  # writes config/controllers/lpv.yaml
    synthesize config/design/lti_comfort.yaml --output /tmp/k.yaml

Prints gamma and the criterion terms of each vertex design against the passive car.
Exit status (src/suspension_core/suspension_core/cli.py): 0 written; 2 bad input, nothing
written (the design file missing, unreadable or invalid, file and field named; an output
that cannot be written, found before the solve; an ill-posed design); 1 the synthesis
failed or the file could not be written (nothing written: the file is written to a
temporary name and renamed).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Sequence

from suspension_core.cli import EXIT_FAILURE, EXIT_OK, EXIT_USAGE, UsageError, check_output_file, print_error

PROG = "synthesize"


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0])
    parser.add_argument("design", help="design YAML (config/design/*.yaml)")
    parser.add_argument("--output", default=None, help="controller file to write (default: the design's output)")
    return parser


def main(args: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit status."""
    opts = build_parser().parse_args(args)
    from suspension_control.design.criterion import TERM_NAMES, controller_terms, passive_terms
    from suspension_control.design.design_config import load_design, synthesize_design
    from suspension_control.design.lmi import IllPosedProblemError, SynthesisError
    from suspension_control.design.static_load import payload_response_m, static_stiffness_n_m
    from suspension_core.controller_file import ControllerFileError, save_vertex_controllers
    from suspension_core.errors import ConfigError

    try:
        spec = load_design(opts.design)  # the project's YAML loader refuses devices, huge or binary files
        output = Path(opts.output) if opts.output else spec.output
        if output is None:
            raise UsageError(f"{opts.design}: field 'design.output': missing and no --output given")
        check_output_file(output, "controller file")
        if output.resolve() == Path(opts.design).resolve():
            raise UsageError(f"controller file {output}: is the design file")
    except (UsageError, ConfigError) as exc:  # found before the solve, which takes seconds
        print_error(PROG, exc)
        return EXIT_USAGE
    try:
        controllers, result = synthesize_design(spec)
    except ConfigError as exc:  # e.g. an interpolated LPV design that fails its verification
        print_error(PROG, f"{exc}; nothing written")
        return EXIT_USAGE
    except IllPosedProblemError as exc:
        print_error(PROG, f"{opts.design}: ill-posed design, nothing written: {exc}")
        return EXIT_USAGE
    except SynthesisError as exc:
        print_error(PROG, f"{opts.design}: synthesis failed, nothing written: {exc}")
        return EXIT_FAILURE
    try:
        save_vertex_controllers(controllers, output)
    except ControllerFileError as exc:
        print_error(PROG, exc)
        return EXIT_FAILURE
    except OSError as exc:  # writable at the check; e.g. the disk filled during the solve
        print_error(PROG, f"controller file {output}: cannot write: {exc.strerror or exc}; nothing written")
        return EXIT_FAILURE
    units = spec.weights.units
    print(f"synthesize: {spec.name}: {len(controllers.vertices)} vertex controller(s) of order {controllers.n_states}, "
          f"weights in {units.length_unit}/{units.force_unit}")
    print(f"  gamma = {result.gamma:.6g} (minimal {result.gamma_optimal:.6g}, relaxation {spec.gamma_relaxation:g}); "
          f"verified closed-loop norms: {', '.join(f'{x:.6g}' for x in result.closed_loop_norms)}")
    print(f"  solver {result.solve_time_s * 1e3:.1f} ms, modelling {result.setup_time_s * 1e3:.1f} ms; "
          f"fastest controller pole {result.conditioning['max_controller_pole_rad_s']:.4g} rad/s")
    passive = passive_terms(spec.vehicle)
    print("  criterion terms (controller / passive)"
          + (f", through the {spec.actuator.bandwidth_hz:g} Hz actuator:" if spec.actuator else ":"))
    print("    " + "  ".join(f"{n:>14s}" for n in ("vertex", *TERM_NAMES)))
    print("    " + "  ".join(f"{s:>14s}" for s in ("passive", *(f"{t:.5g}" for t in passive))))
    for vertex, rho in zip(controllers.vertices, controllers.metadata["vertex_rho"]):
        terms = controller_terms(spec.vehicle, vertex.continuous, controllers.c0_n_s_per_m,
                                 controllers.inputs, spec.actuator)
        label = f"rho=({rho[0]:.2f},{rho[1]:.2f})"
        print("    " + "  ".join(f"{s:>14s}" for s in (label, *(f"{t:.5g} ({t / p:.3f})" for t, p in zip(terms, passive)))))
    check = controllers.metadata.get("verification")
    if check:
        print(f"  interpolated LPV verified: stable frozen at {check['frozen_grid_points']} points (slowest pole "
              f"{check['frozen_max_real_eig']:.3g} 1/s), common Lyapunov matrix (margin "
              f"{check['common_lyapunov_margin']:.3g}): any rate of rho")
    stiffness = min(static_stiffness_n_m(spec.vehicle, v.continuous, controllers.c0_n_s_per_m,
                                         controllers.inputs) for v in controllers.vertices)
    print(f"  inputs: {', '.join(controllers.inputs)}; static stiffness with the spring: {stiffness:.4g} N/m "
          f"(k = {spec.vehicle.spring_stiffness_n_m:g})")
    passive_sag = payload_response_m(spec.vehicle, None, spec.vehicle.damping_n_s_m)
    sags = [payload_response_m(spec.vehicle, v.continuous, controllers.c0_n_s_per_m,
                               controllers.inputs) for v in controllers.vertices]
    print("  100 kg payload ramped in over 2 s (linear car): peak / final z_def "
          + ", ".join(f"{1e3 * low:.1f} / {1e3 * final:.1f} mm" for low, final in sags)
          + f" (passive {1e3 * passive_sag[0]:.1f} / {1e3 * passive_sag[1]:.1f} mm)")
    print(f"  written {output} ({controllers.design_hash[:19]}...)")
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
