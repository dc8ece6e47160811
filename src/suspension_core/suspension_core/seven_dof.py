"""The linear 7-DOF full vehicle: chassis heave, pitch and roll on four corners (``docs/full-vehicle.md``).

Degrees of freedom, ``q = [z, theta, phi, z_w_fl, z_w_fr, z_w_rl, z_w_rr]``: the heave of the
chassis' centre of gravity, its pitch (> 0 nose down) and roll (> 0 left side up) about axes
through it (ISO 8855: x forward, y to the left, z up), and the four wheel heights, all from
static equilibrium, small angles. Held: longitudinal, lateral and yaw motion. Each corner is
the quarter car of ``docs/method.md`` Section 1 (spring k, damper c, tire k_t, a force
actuator u in parallel with the suspension, positive upward on the chassis, its reaction on
the wheel) between the chassis point above the wheel, at height ``z - x theta + y phi``, and
the wheel; an axle's anti-roll bar is a torsional spring between its left and right wheel
travel. State ``x = [q, q']``; inputs the four road heights then the four actuator forces
(corners in the order of :data:`suspension_core.full_vehicle.CORNERS`); outputs
:data:`OUTPUT_NAMES`.

Prints the modes and static loads of a car file::

    python -m suspension_core.seven_dof [--vehicle config/vehicle/renault_scenic_full.yaml]

Plain numpy, no ROS.
"""
from __future__ import annotations

import argparse
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from suspension_core.cli import EXIT_OK, EXIT_USAGE, print_error
from suspension_core.errors import ConfigError
from suspension_core.full_vehicle import CORNERS, FullVehicleParameters, load_full_vehicle
from suspension_core.paths import resolve_path
from suspension_core.state_space import StateSpace

#: The shipped car, relative to the repository root.
DEFAULT_VEHICLE_FILE = "config/vehicle/renault_scenic_full.yaml"
#: Names of the generalized coordinates q (the first half of the state; the second is q').
COORDINATE_NAMES: tuple[str, ...] = ("heave_m", "pitch_rad", "roll_rad") + tuple(f"wheel_height_{c}_m" for c in CORNERS)
#: Names of the inputs, in order.
INPUT_NAMES: tuple[str, ...] = (tuple(f"road_height_{c}_m" for c in CORNERS)
                                + tuple(f"actuator_force_{c}_n" for c in CORNERS))
#: Names of the outputs, in order. Deflections ``z_def = chassis - wheel`` at each corner
#: (< 0 compressed); the chassis' heave, pitch, roll, their rates and accelerations; the
#: vertical acceleration at the seat; the change of each tire's load from static (> 0: more
#: load); the chassis height and vertical acceleration above each wheel and the wheel heights
#: (what a corner's quarter car calls z_s, z_s'' and z_us).
OUTPUT_NAMES: tuple[str, ...] = (
    tuple(f"deflection_{c}_m" for c in CORNERS)
    + ("heave_m", "pitch_rad", "roll_rad", "heave_rate_m_s", "pitch_rate_rad_s", "roll_rate_rad_s",
       "heave_accel_m_s2", "pitch_accel_rad_s2", "roll_accel_rad_s2", "seat_accel_m_s2")
    + tuple(f"tire_force_change_{c}_n" for c in CORNERS)
    + tuple(f"chassis_height_{c}_m" for c in CORNERS)
    + tuple(f"chassis_accel_{c}_m_s2" for c in CORNERS)
    + tuple(f"wheel_height_{c}_m" for c in CORNERS)
)


@dataclass(frozen=True)
class _Matrices:
    """The second-order model ``M q'' + C q' + K q = B_r z_r + G^T u`` and the corner map G."""

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    B_road: np.ndarray
    G: np.ndarray
    T: np.ndarray


def _matrices(vehicle: FullVehicleParameters, damping_n_s_m: float | None) -> _Matrices:
    positions = [vehicle.corner_position_m(name) for name in CORNERS]
    # Chassis height above each wheel, small angles: z - x theta + y phi (pitch > 0 lowers the nose).
    T = np.array([[1.0, -x, y] for x, y in positions])
    G = np.hstack([T, -np.eye(4)])  # deflections d = G q
    corners = vehicle.corners
    k = np.diag([c.spring_stiffness_n_m for c in corners])
    c = np.diag([c.damping_n_s_m if damping_n_s_m is None else float(damping_n_s_m) for c in corners])
    # A bar of roll stiffness K twisted by (d_left - d_right) / t stores K/2 ((d_l - d_r) / t)^2:
    # a spring K / t^2 between the two deflections.
    for left, right in ((0, 1), (2, 3)):
        name = CORNERS[left]
        rate = vehicle.anti_roll_bar_n_m_rad(name) / vehicle.track_m(name) ** 2
        k[np.ix_((left, right), (left, right))] += rate * np.array([[1.0, -1.0], [-1.0, 1.0]])
    kt = np.diag([c.tire_stiffness_n_m for c in corners])
    K = G.T @ k @ G
    K[3:, 3:] += kt
    M = np.diag([vehicle.sprung_mass_kg, vehicle.pitch_inertia_kg_m2, vehicle.roll_inertia_kg_m2]
                + [c.unsprung_mass_kg for c in corners])
    B_road = np.vstack([np.zeros((3, 4)), kt])
    return _Matrices(M=M, C=G.T @ c @ G, K=K, B_road=B_road, G=G, T=T)


def seven_dof(vehicle: FullVehicleParameters, *, damping_n_s_m: float | None = None,
              seat_from_front_axle_m: float | None = None, seat_left_of_centre_m: float | None = None) -> StateSpace:
    """The linear 7-DOF car as a state-space model.

    Parameters
    ----------
    vehicle : FullVehicleParameters
        The car.
    damping_n_s_m : float, optional
        One linear damping at every corner in place of the corners' own (0: the pure
        active car, as :func:`suspension_core.linear_models.quarter_car`).
    seat_from_front_axle_m, seat_left_of_centre_m : float, optional
        The point of ``seat_accel_m_s2`` (default: the vehicle's seat).

    Returns
    -------
    StateSpace
        State ``[q, q']`` (14, :data:`COORDINATE_NAMES` then their rates), inputs
        :data:`INPUT_NAMES` (m, N), outputs :data:`OUTPUT_NAMES`.
    """
    mats = _matrices(vehicle, damping_n_s_m)
    n = 7
    M_inv = np.diag(1.0 / np.diag(mats.M))
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-M_inv @ mats.K, -M_inv @ mats.C]])
    B = np.vstack([np.zeros((n, 8)), M_inv @ np.hstack([mats.B_road, mats.G.T])])
    zeros_q, zeros_u = np.zeros((4, n)), np.zeros((4, 8))
    acc_A, acc_B = A[n:], B[n:]  # q'' = acc_A x + acc_B [z_r; u]
    x_seat = vehicle.cg_from_front_axle_m - (vehicle.seat_from_front_axle_m if seat_from_front_axle_m is None
                                             else float(seat_from_front_axle_m))
    y_seat = vehicle.seat_left_of_centre_m if seat_left_of_centre_m is None else float(seat_left_of_centre_m)
    seat = np.array([1.0, -x_seat, y_seat])
    kt = np.diag(mats.B_road[3:])
    wheels = np.hstack([np.zeros((4, 3)), np.eye(4)])
    rows_C = [
        np.hstack([mats.G, zeros_q]),                        # deflections
        np.hstack([np.eye(3), np.zeros((3, 2 * n - 3))]),     # heave, pitch, roll
        np.hstack([np.zeros((3, n)), np.eye(3), np.zeros((3, 4))]),    # their rates
        acc_A[:3],                                           # their accelerations
        seat @ acc_A[:3],                                    # at the seat
        np.hstack([-np.diag(kt) @ wheels, zeros_q]),         # k_t (z_r - z_w)
        np.hstack([mats.T, np.zeros((4, 4)), zeros_q]),      # chassis above each wheel
        mats.T @ acc_A[:3],                                  # its acceleration
        np.hstack([wheels, zeros_q]),                        # wheel heights
    ]
    rows_D = [
        zeros_u, np.zeros((3, 8)), np.zeros((3, 8)), acc_B[:3], seat @ acc_B[:3],
        np.hstack([np.diag(kt), np.zeros((4, 4))]), zeros_u, mats.T @ acc_B[:3], zeros_u,
    ]
    C = np.vstack([np.atleast_2d(r) for r in rows_C])
    D = np.vstack([np.atleast_2d(r) for r in rows_D])
    return StateSpace(A, B, C, D)


#: A corner controller's inputs (:data:`suspension_core.linear_models.CONTROLLER_INPUTS`) as
#: 7-DOF outputs of its corner: what the corner's PlantMeasurement gives.
_CORNER_INPUT_OUTPUTS = {"deflection_m": "deflection_{}_m", "sprung_accel_m_s2": "chassis_accel_{}_m_s2"}


def corner_controllers_loop(vehicle: FullVehicleParameters, controllers: dict[str, StateSpace],
                            inputs: dict[str, Sequence[str]], c0_n_s_per_m: dict[str, float]) -> StateSpace:
    """The linear 7-DOF car (no dampers) closed by one controller per corner, as the graph runs them.

    Each corner's force is ``u = K(y) - c0 z_def'`` (the law of a vertex-controller file,
    :class:`suspension_core.controller_file.VertexControllerSet`), ``y`` the corner's own
    measurements (its deflection, the chassis acceleration above its wheel). Continuous time:
    the controllers' continuous realizations; the algebraic loop through the acceleration's
    direct term is solved exactly.

    Parameters
    ----------
    vehicle : FullVehicleParameters
        The car.
    controllers : dict of str to StateSpace
        Per corner (:data:`CORNERS`), the continuous controller, inputs in the order of ``inputs``.
    inputs : dict of str to sequence of str
        Per corner, the controller's input names (``deflection_m``, ``sprung_accel_m_s2``).
    c0_n_s_per_m : dict of str to float
        Per corner, the passive part's damping.

    Returns
    -------
    StateSpace
        State ``[x (14, as seven_dof), the controllers' states (corner order)]``; inputs the four
        road heights; outputs :data:`OUTPUT_NAMES` then the four actuator forces.
    """
    car = seven_dof(vehicle, damping_n_s_m=0.0)
    A, B, C, D = car.A, car.B, car.C, car.D
    n_k = sum(controllers[c].A.shape[0] for c in CORNERS)
    b_r, b_u = B[:, :4], B[:, 4:]
    rows = [output_index(_CORNER_INPUT_OUTPUTS[name].format(c)) for c in CORNERS for name in inputs[c]]
    n_y = len(rows)
    c_y, d_yr, d_yu = C[rows], D[rows, :4], D[rows, 4:]
    a_k, b_k, c_k, d_k = np.zeros((n_k, n_k)), np.zeros((n_k, n_y)), np.zeros((4, n_k)), np.zeros((4, n_y))
    state, column = 0, 0
    for i, c in enumerate(CORNERS):
        k, m, p = controllers[c], controllers[c].A.shape[0], len(inputs[c])
        if k.B.shape[1] != p:
            raise ValueError(f"{c}: the controller has {k.B.shape[1]} inputs, {p} names given")
        a_k[state:state + m, state:state + m] = k.A
        b_k[state:state + m, column:column + p] = k.B
        c_k[i, state:state + m] = k.C[0]
        d_k[i, column:column + p] = k.D[0]
        state, column = state + m, column + p
    # The passive part on each corner's deflection rate: z_def' = G q' (a position row times A).
    rate_rows = np.vstack([C[output_index(f"deflection_{c}_m")] @ A for c in CORNERS])
    c0 = np.diag([c0_n_s_per_m[c] for c in CORNERS])
    # u = C_k x_k + D_k (C_y x + D_yr r + D_yu u) - c0 R x, solved for u.
    solve = np.linalg.inv(np.eye(4) - d_k @ d_yu)
    u_x, u_k, u_r = solve @ (d_k @ c_y - c0 @ rate_rows), solve @ c_k, solve @ d_k @ d_yr
    y_x, y_k, y_r = c_y + d_yu @ u_x, d_yu @ u_k, d_yr + d_yu @ u_r
    A_cl = np.block([[A + b_u @ u_x, b_u @ u_k], [b_k @ y_x, a_k + b_k @ y_k]])
    B_cl = np.vstack([b_r + b_u @ u_r, b_k @ y_r])
    C_cl = np.vstack([np.hstack([C + D[:, 4:] @ u_x, D[:, 4:] @ u_k]), np.hstack([u_x, u_k])])
    D_cl = np.vstack([D[:, :4] + D[:, 4:] @ u_r, u_r])
    return StateSpace(A_cl, B_cl, C_cl, D_cl)


def output_index(name: str) -> int:
    """The row of output ``name`` (:data:`OUTPUT_NAMES`); ValueError naming the known ones otherwise."""
    if name not in OUTPUT_NAMES:
        raise ValueError(f"unknown output {name!r} (known: {', '.join(OUTPUT_NAMES)})")
    return OUTPUT_NAMES.index(name)


def input_index(name: str) -> int:
    """The column of input ``name`` (:data:`INPUT_NAMES`); ValueError naming the known ones otherwise."""
    if name not in INPUT_NAMES:
        raise ValueError(f"unknown input {name!r} (known: {', '.join(INPUT_NAMES)})")
    return INPUT_NAMES.index(name)


@dataclass(frozen=True)
class VehicleMode:
    """A vibration mode of the 7-DOF car.

    Attributes
    ----------
    name : str
        ``heave``, ``pitch``, ``roll`` (a chassis mode: the chassis holds most of its kinetic
        energy), or a wheel-hop mode named by the wheel motion it is closest to
        (``front wheel hop, in phase``, ``wheel hop, left against right``...).
    frequency_hz : float
        Undamped natural frequency |s| / (2 pi).
    damping_ratio : float
        -Re s / |s|.
    energy_share : dict
        Share of the mode's kinetic energy in each coordinate (:data:`COORDINATE_NAMES`), sums to 1.
    """

    name: str
    frequency_hz: float
    damping_ratio: float
    energy_share: dict[str, float]


#: Wheel motions a wheel-hop mode is named after (FL, FR, RL, RR).
_WHEEL_PATTERNS: tuple[tuple[str, tuple[float, ...]], ...] = (
    ("front wheel hop, in phase", (1, 1, 0, 0)),
    ("front wheel hop, anti-phase", (1, -1, 0, 0)),
    ("rear wheel hop, in phase", (0, 0, 1, 1)),
    ("rear wheel hop, anti-phase", (0, 0, 1, -1)),
    ("wheel hop, all in phase", (1, 1, 1, 1)),
    ("wheel hop, front against rear", (1, 1, -1, -1)),
    ("wheel hop, left against right", (1, -1, 1, -1)),
    ("wheel hop, diagonal", (1, -1, -1, 1)),
)


def mode_name(share: np.ndarray, wheel_shape: np.ndarray) -> str:
    """The name of a mode from its energy share per coordinate (heave, pitch, roll, then the
    wheels) and its wheel shape: a body mode, or the wheel-hop pattern it fits best."""
    if share[:3].sum() > 0.5:
        return ("heave", "pitch", "roll")[int(np.argmax(share[:3]))]
    fits = [abs(np.vdot(np.array(p, dtype=float) / np.linalg.norm(p), wheel_shape)) for _, p in _WHEEL_PATTERNS]
    return _WHEEL_PATTERNS[int(np.argmax(fits))][0]


def modes(vehicle: FullVehicleParameters, damping_n_s_m: float | None = None) -> list[VehicleMode]:
    """The oscillating modes of the 7-DOF car, sorted by frequency.

    Parameters
    ----------
    vehicle : FullVehicleParameters
        The car.
    damping_n_s_m : float, optional
        As in :func:`seven_dof` (0: the undamped modes).

    Returns
    -------
    list of VehicleMode
        One per complex pole pair (an overdamped mode, two real poles, is left out).
    """
    mats = _matrices(vehicle, damping_n_s_m)
    system = seven_dof(vehicle, damping_n_s_m=damping_n_s_m)
    poles, vectors = np.linalg.eig(system.A)
    masses = np.diag(mats.M)
    found = [vehicle_mode(pole, vector[:7], masses) for pole, vector in zip(poles, vectors.T) if pole.imag > 1e-9]
    return sorted((mode for mode in found if mode is not None), key=lambda mode: mode.frequency_hz)


def vehicle_mode(pole: complex, shape: np.ndarray, masses: np.ndarray) -> VehicleMode | None:
    """The mode of one continuous-time pole and its shape in the 7-DOF's coordinates.

    Parameters
    ----------
    pole : complex
        The pole [1/s] (upper half-plane).
    shape : ndarray, shape (7,)
        Its shape in heave, pitch, roll and the four wheel heights (:data:`COORDINATE_NAMES`).
    masses : ndarray, shape (7,)
        Mass or inertia of each coordinate (its share of the mode's kinetic energy).

    Returns
    -------
    VehicleMode or None
        None for a shape with no energy.
    """
    energy = masses * np.abs(shape) ** 2
    if energy.sum() <= 0.0:
        return None
    share = energy / energy.sum()
    wheel_shape = shape[3:] / (np.linalg.norm(shape[3:]) or 1.0)
    return VehicleMode(name=mode_name(share, wheel_shape), frequency_hz=float(abs(pole) / (2 * math.pi)),
                       damping_ratio=float(-pole.real / abs(pole)),
                       energy_share=dict(zip(COORDINATE_NAMES, (float(x) for x in share))))


@dataclass(frozen=True)
class StaticState:
    """The 7-DOF car at rest under gravity, from its unloaded springs and tires.

    Attributes
    ----------
    heave_m, pitch_rad, roll_rad : float
        Chassis position (heave < 0: it sinks; pitch > 0: nose down).
    spring_deflection_m, tire_deflection_m : dict
        Per corner, < 0 compressed.
    spring_force_n, tire_load_n : dict
        Per corner, the suspension's force (springs and anti-roll bar) on the chassis and the
        tire's load on the road (both > 0 in compression).
    """

    heave_m: float
    pitch_rad: float
    roll_rad: float
    spring_deflection_m: dict[str, float]
    tire_deflection_m: dict[str, float]
    spring_force_n: dict[str, float]
    tire_load_n: dict[str, float]


def static_deflections(vehicle: FullVehicleParameters) -> StaticState:
    """Solve ``K q = f_gravity`` for the car at rest on a flat road.

    Parameters
    ----------
    vehicle : FullVehicleParameters
        The car.

    Returns
    -------
    StaticState
        Deflections and forces per corner; the tire loads sum to the total weight and, with
        the centre of gravity on the centre plane, equal
        :func:`suspension_core.full_vehicle.static_corner_loads_n`.
    """
    mats = _matrices(vehicle, None)
    g = vehicle.gravity_m_s2
    weight = -g * np.array([vehicle.sprung_mass_kg, 0.0, 0.0] + [c.unsprung_mass_kg for c in vehicle.corners])
    q = np.linalg.solve(mats.K, weight)
    d = mats.G @ q
    kt = np.diag(mats.B_road[3:])
    suspension = mats.K - np.diag(np.r_[0.0, 0.0, 0.0, kt])  # G^T (k + bars) G
    # The wheel rows of K_susp q: minus the suspension's force on each wheel, i.e. its force on the
    # chassis (the wheel rows of G are -I), > 0 in compression.
    spring_force = suspension[3:] @ q
    return StaticState(heave_m=float(q[0]), pitch_rad=float(q[1]), roll_rad=float(q[2]),
                       spring_deflection_m=dict(zip(CORNERS, map(float, d))),
                       tire_deflection_m=dict(zip(CORNERS, map(float, q[3:]))),
                       spring_force_n=dict(zip(CORNERS, map(float, spring_force))),
                       tire_load_n=dict(zip(CORNERS, map(float, -kt * q[3:]))))


def mode_similarity(a: dict[str, float], b: dict[str, float]) -> float:
    """How alike two modes' energy shares are (1: the same distribution; the Bhattacharyya coefficient)."""
    return sum(math.sqrt(a[key] * b[key]) for key in a)


def modes_table(vehicle: FullVehicleParameters) -> str:
    """The modes (passive and undamped) and the static state as Markdown tables."""
    lines = ["| mode | f passive [Hz] | zeta passive | f undamped [Hz] | energy: heave / pitch / roll / wheels |",
             "|---|---|---|---|---|"]
    undamped_modes = modes(vehicle, damping_n_s_m=0.0)
    for passive in modes(vehicle):
        # The undamped mode of the most similar shape (sorting by frequency may order them otherwise).
        undamped = max(undamped_modes, key=lambda m: mode_similarity(m.energy_share, passive.energy_share))
        undamped_modes.remove(undamped)
        s = passive.energy_share
        wheels = sum(v for key, v in s.items() if key.startswith("wheel"))
        lines.append(f"| {passive.name} | {passive.frequency_hz:.3f} | {passive.damping_ratio:.3f} | "
                     f"{undamped.frequency_hz:.3f} | {s['heave_m']:.0%} / {s['pitch_rad']:.0%} / "
                     f"{s['roll_rad']:.0%} / {wheels:.0%} |")
    rest = static_deflections(vehicle)
    lines += ["", f"At rest: heave {rest.heave_m * 1e3:.1f} mm, pitch {math.degrees(rest.pitch_rad):.3f} deg "
                  f"(> 0 nose down), roll {math.degrees(rest.roll_rad):.3f} deg.", "",
              "| corner | tire load [N] | spring force [N] | spring deflection [mm] | tire deflection [mm] |",
              "|---|---|---|---|---|"]
    for c in CORNERS:
        lines.append(f"| {c} | {rest.tire_load_n[c]:.0f} | {rest.spring_force_n[c]:.0f} | "
                     f"{rest.spring_deflection_m[c] * 1e3:.1f} | {rest.tire_deflection_m[c] * 1e3:.1f} |")
    total = sum(rest.tire_load_n.values())
    lines.append(f"| sum | {total:.0f} | | | |")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Print :func:`modes_table` of a car file; a bad file is refused in one line (exit code 2)."""
    parser = argparse.ArgumentParser(prog="seven_dof", description=__doc__.splitlines()[0])
    parser.add_argument("--vehicle", type=Path, default=None,
                        help=f"full-vehicle YAML (default: {DEFAULT_VEHICLE_FILE})")
    args = parser.parse_args(argv)
    try:
        path = args.vehicle or resolve_path(DEFAULT_VEHICLE_FILE, source="--vehicle", field="default")
        vehicle = load_full_vehicle(path)
    except ConfigError as exc:
        print_error(parser.prog, exc)
        return EXIT_USAGE
    print(modes_table(vehicle))
    return EXIT_OK


if __name__ == "__main__":
    raise SystemExit(main())
