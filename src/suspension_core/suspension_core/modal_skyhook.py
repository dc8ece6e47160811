"""The modal Skyhook of the full vehicle: heave, pitch and roll damped against the sky, forces shared by the corners.

One law for the whole car, in place of four corner controllers. The chassis' modal motion
is damped by modal forces,

    F_heave = -c_z z',   M_pitch = -c_theta theta',   M_roll = -c_phi phi',

and each corner adds a passive part ``-c0 d_i'`` (its deflection rate), as the quarter car's
Skyhook does (:mod:`suspension_core.skyhook`, whose ``(1 - alpha) c_sky`` it is). The actuator
forces replace the dampers (the active car): ``u_i = -c0 d_i' + (D m)_i``.

The signals are those a car has:

* ``z'``, the heave rate at the centre of gravity: the corner accelerometers (each
  measurement's ``sprung_accel_m_s2``, the chassis above the wheel) fitted to a rigid body
  (:meth:`ModalSkyhookLaw.heave_accel_m_s2`), then integrated by the quarter car's leaky
  integrator (``suspension_control.runtime.strategies.LeakyIntegrator``, time constant
  ``velocity_estimator_time_constant_s``);
* ``theta'`` and ``phi'``, pitch and roll rates from a gyro: the rates of the chassis state
  (``suspension_msgs/ChassisState``, what an IMU gives);
* ``d_i'``, each corner's deflection rate (its PlantMeasurement).

Distribution. The corner forces ``u`` (upward on the chassis, in the order of
:data:`suspension_core.full_vehicle.CORNERS`) make the modal forces ``m = A u`` with

    A = [[1, 1, 1, 1], [-x_1, ..., -x_4], [y_1, ..., y_4]]

(``(x_i, y_i)`` from :meth:`~suspension_core.full_vehicle.FullVehicleParameters.corner_position_m`;
ISO 8855 as :mod:`suspension_core.seven_dof`: an upward force ahead of the centre of gravity
lifts the nose, pitch > 0 is nose down; on the left it raises the left side, roll > 0). Four
forces, three modal forces: the minimum-norm solution ``D = A^T (A A^T)^-1`` (the
pseudo-inverse) gives them with no warp (the fourth, diagonal pattern
``(t_r, -t_r, -t_f, t_f)``, which moves the chassis not at all). ``A D = I`` is checked when
the law is built. A pure heave
force is then shared in proportion to the corners' static loads (front and rear by the lever
rule, ``u_front / u_rear = b / a``), a pure roll moment left against right.

``D^T`` is also the rigid-body fit of four corner values: the chassis height above each wheel
is ``T q`` with ``T = A^T``, so ``D^T = (T^T T)^-1 T^T`` recovers heave, pitch and roll from it.
Its first row turns the four corner accelerations into the heave acceleration at the centre of
gravity (the plain mean would be the acceleration at the corners' centroid, 0.21 m behind the
centre of gravity of the shipped car, and so carry pitch).

Force bound: when a corner would exceed ``force_limit_n``, the modal part is scaled down as a
whole (all four corners), so that the modal forces keep their ratios; the passive part stays
(and is clipped if it alone exceeds the bound).

Parameters: ``config/controllers/modal_skyhook.yaml`` (:func:`load_modal_skyhook_parameters`).
The linear closed loop for design and checks: :func:`modal_skyhook_loop`; the tuning of the
shipped gains: ``tools/tune_modal_skyhook.py``. Plain Python and numpy, no ROS.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from suspension_core.fields import MappingFields
from suspension_core.full_vehicle import CORNERS, FullVehicleParameters
from suspension_core.paths import resolve_path
from suspension_core.seven_dof import OUTPUT_NAMES, output_index, seven_dof
from suspension_core.state_space import StateSpace
from suspension_core.yaml_io import load_yaml_block

_TOP_KEY = "modal_skyhook"
#: The modal forces, in the order of :meth:`ModalSkyhookLaw.modal_map` rows.
MODAL_NAMES: tuple[str, ...] = ("heave_force_n", "pitch_moment_n_m", "roll_moment_n_m")
#: Largest |A D - I| accepted when the law is built (a well-posed car gives about 1e-16).
DISTRIBUTION_TOLERANCE = 1e-9


@dataclass(frozen=True)
class ModalSkyhookParameters:
    """The modal Skyhook's gains and estimator, SI units (``config/controllers/modal_skyhook.yaml``).

    Attributes
    ----------
    heave_damping_n_s_m : float
        c_z, the heave force per heave rate [N s/m], >= 0.
    pitch_damping_n_m_s_rad : float
        c_theta, the pitch moment per pitch rate [N m s/rad], >= 0.
    roll_damping_n_m_s_rad : float
        c_phi, the roll moment per roll rate [N m s/rad], >= 0.
    passive_damping_n_s_m : float
        c0, each corner's passive part per deflection rate [N s/m], >= 0.
    velocity_estimator_time_constant_s : float
        tau of the leaky integrator that estimates the heave rate [s], > 0.
    vehicle_file : Path
        The full vehicle the gains are for (resolved).
    source : str
        The file the parameters came from.
    """

    heave_damping_n_s_m: float
    pitch_damping_n_m_s_rad: float
    roll_damping_n_m_s_rad: float
    passive_damping_n_s_m: float
    velocity_estimator_time_constant_s: float
    vehicle_file: Path
    source: str = "<mapping>"

    @classmethod
    def from_mapping(cls, data: Any, source: str | Path = "<mapping>",
                     base_dirs: Sequence[Path] = ()) -> "ModalSkyhookParameters":
        """Validate and build from the ``modal_skyhook:`` block.

        Raises
        ------
        ConfigError
            One line naming the file and the field: a missing, unknown (a typo), negative or
            non-finite value, a time constant that is not > 0, or a vehicle file not found.
        """
        fields = MappingFields(data, source, _TOP_KEY)
        gains = {key: fields.number(key, minimum=0.0) for key in (
            "heave_damping_n_s_m", "pitch_damping_n_m_s_rad", "roll_damping_n_m_s_rad", "passive_damping_n_s_m")}
        tau = fields.number("velocity_estimator_time_constant_s", positive=True)
        vehicle = fields.string("vehicle_file")
        fields.used.add("tuning")  # how the gains were found: read by people, not by the law
        fields.finish()
        vehicle_file = resolve_path(vehicle, list(base_dirs), source=source, field=f"{_TOP_KEY}.vehicle_file")
        return cls(velocity_estimator_time_constant_s=tau, vehicle_file=vehicle_file, source=str(source), **gains)


def load_modal_skyhook_parameters(path: str | Path) -> ModalSkyhookParameters:
    """Read :class:`ModalSkyhookParameters` from the ``modal_skyhook:`` block of a YAML file.

    The vehicle file is looked for as every file the stack reads (:func:`suspension_core.paths.resolve_path`:
    the file's folder, the current folder, the repository root).

    Raises
    ------
    ConfigError
        The file cannot be read, or a field is invalid (one line naming the file and field).
    """
    return ModalSkyhookParameters.from_mapping(load_yaml_block(path, _TOP_KEY, alone=True), path, [Path(path).parent])


def modal_map(vehicle: FullVehicleParameters) -> np.ndarray:
    """``A`` (3 x 4): the heave force, pitch and roll moments of the four corner forces.

    Rows :data:`MODAL_NAMES`, columns :data:`~suspension_core.full_vehicle.CORNERS`; the
    transpose of the 7-DOF's map from (heave, pitch, roll) to the chassis height above each wheel.
    """
    positions = [vehicle.corner_position_m(name) for name in CORNERS]
    return np.array([[1.0] * 4, [-x for x, _ in positions], [y for _, y in positions]])


def distribution_matrix(vehicle: FullVehicleParameters) -> np.ndarray:
    """``D`` (4 x 3): the minimum-norm corner forces of unit modal forces, ``A D = I`` checked.

    Raises
    ------
    ValueError
        The corners cannot make every modal force (a degenerate geometry).
    """
    a = modal_map(vehicle)
    d = a.T @ np.linalg.inv(a @ a.T)
    error = float(np.max(np.abs(a @ d - np.eye(3))))
    if not error <= DISTRIBUTION_TOLERANCE:
        raise ValueError(f"{vehicle.name}: the corner forces cannot reproduce the modal forces "
                         f"(|A D - I| = {error:.3g})")
    return d


class ModalSkyhookLaw:
    """The modal Skyhook for one car: modal forces from the rates, shared by the corners.

    Stateless: the heave rate estimator is the caller's (see the module docstring), so that
    the law is the same function at run time and in :func:`modal_skyhook_loop`.

    Parameters
    ----------
    vehicle : FullVehicleParameters
        The car (corner positions).
    parameters : ModalSkyhookParameters
        Gains.
    force_limit_n : float
        Bound of each corner's force [N], > 0.
    """

    def __init__(self, vehicle: FullVehicleParameters, parameters: ModalSkyhookParameters,
                 force_limit_n: float) -> None:
        if not (math.isfinite(force_limit_n) and force_limit_n > 0.0):
            raise ValueError(f"force_limit_n must be finite and > 0, got {force_limit_n}")
        self.vehicle = vehicle
        self.parameters = parameters
        self.force_limit_n = float(force_limit_n)
        self.modal_map = modal_map(vehicle)
        self.distribution = distribution_matrix(vehicle)
        # Plain floats: the run-time step is four corners of scalar arithmetic (cheaper than
        # numpy on 4-vectors at 1 kHz).
        self._columns = [tuple(float(v) for v in self.distribution[:, j]) for j in range(3)]
        self._heave_fit = self._columns[0]
        p = parameters
        self._gains = (p.heave_damping_n_s_m, p.pitch_damping_n_m_s_rad, p.roll_damping_n_m_s_rad)
        self._c0 = p.passive_damping_n_s_m

    def heave_accel_m_s2(self, corner_accels_m_s2: Sequence[float]) -> float:
        """The heave acceleration at the centre of gravity from the four corner accelerometers [m/s^2].

        The heave of the rigid-body fit (first row of ``D^T``), exact for a rigid chassis.
        """
        f = self._heave_fit
        a = corner_accels_m_s2
        return f[0] * a[0] + f[1] * a[1] + f[2] * a[2] + f[3] * a[3]

    def modal_forces(self, heave_rate_m_s: float, pitch_rate_rad_s: float, roll_rate_rad_s: float) -> tuple[float, ...]:
        """``(F_heave [N], M_pitch [N m], M_roll [N m])`` = ``-(c_z z', c_theta theta', c_phi phi')``."""
        c_z, c_theta, c_phi = self._gains
        return -c_z * heave_rate_m_s, -c_theta * pitch_rate_rad_s, -c_phi * roll_rate_rad_s

    def distribute(self, modal: Sequence[float]) -> list[float]:
        """The four corner forces ``D m`` of the modal forces ``m`` [N] (no bound)."""
        f, mp, mr = modal
        h, p, r = self._columns
        return [h[i] * f + p[i] * mp + r[i] * mr for i in range(4)]

    def passive_forces(self, deflection_rates_m_s: Sequence[float], damping_n_s_m: float | None = None) -> list[float]:
        """``-c d_i'`` per corner [N] (``c`` = the law's c0 unless given), each within the force bound."""
        c = self._c0 if damping_n_s_m is None else damping_n_s_m
        limit = self.force_limit_n
        return [min(limit, max(-limit, -c * rate)) for rate in deflection_rates_m_s]

    def corner_forces(self, heave_rate_m_s: float, pitch_rate_rad_s: float, roll_rate_rad_s: float,
                      deflection_rates_m_s: Sequence[float]) -> tuple[list[float], bool]:
        """The four actuator forces [N] and whether the bound scaled the modal part.

        Parameters
        ----------
        heave_rate_m_s : float
            z' (estimated) at the centre of gravity [m/s].
        pitch_rate_rad_s, roll_rate_rad_s : float
            theta' and phi' [rad/s] (ISO 8855: pitch > 0 nose down, roll > 0 left up).
        deflection_rates_m_s : sequence of 4 floats
            d_i' per corner, in :data:`~suspension_core.full_vehicle.CORNERS` order [m/s].

        Returns
        -------
        list of float
            ``-c0 d_i' + s (D m)_i``, with ``s`` in [0, 1] the largest scale that keeps every
            corner within ``+- force_limit_n`` (1 when none would exceed it).
        bool
            True when ``s < 1`` (saturated).
        """
        modal = self.distribute(self.modal_forces(heave_rate_m_s, pitch_rate_rad_s, roll_rate_rad_s))
        passive = self.passive_forces(deflection_rates_m_s)
        limit = self.force_limit_n
        scale = 1.0
        for p, m in zip(passive, modal):
            # |p + s m| <= limit with |p| <= limit: s <= (limit - p) / m (m > 0) or (-limit - p) / m (m < 0).
            if m > 0.0 and p + m > limit:
                scale = min(scale, (limit - p) / m)
            elif m < 0.0 and p + m < -limit:
                scale = min(scale, (-limit - p) / m)
        forces = [p + scale * m for p, m in zip(passive, modal)]
        return [min(limit, max(-limit, u)) for u in forces], scale < 1.0


def modal_skyhook_loop(vehicle: FullVehicleParameters, parameters: ModalSkyhookParameters) -> StateSpace:
    """The linear 7-DOF car closed by the modal Skyhook (no force bound), for design and checks.

    The car is :func:`suspension_core.seven_dof.seven_dof` without dampers (the actuators replace
    them). The heave rate is the leaky integral of the fitted heave acceleration, an extra state
    ``v' = z'' - v / tau`` (for a rigid chassis the fit is z'' exactly); pitch and roll rates are
    the model's own. Continuous time: the 1 ms sampling of the node shifts the body modes
    (1 to 2 Hz) by a fraction of a degree.

    Returns
    -------
    StateSpace
        State ``[x (14, as seven_dof), v]``; inputs the four road heights
        (``road_height_<corner>_m``); outputs :data:`~suspension_core.seven_dof.OUTPUT_NAMES`
        then the four actuator forces ``actuator_force_<corner>_n`` (:data:`LOOP_OUTPUT_NAMES`).
    """
    car = seven_dof(vehicle, damping_n_s_m=0.0)
    law = ModalSkyhookLaw(vehicle, parameters, force_limit_n=1.0)
    p = parameters
    # u = K_x x + k_v v: the passive part on the deflection rates, the modal part on v and the
    # pitch and roll rates (the rates of q are the second half of x).
    rates = np.hstack([np.zeros((7, 7)), np.eye(7)])
    g = car.C[[output_index(f"deflection_{c}_m") for c in CORNERS]][:, :7]  # d = G q
    k_x = -p.passive_damping_n_s_m * g @ rates
    d = law.distribution
    k_x -= (p.pitch_damping_n_m_s_rad * np.outer(d[:, 1], rates[1])
            + p.roll_damping_n_m_s_rad * np.outer(d[:, 2], rates[2]))
    k_v = -p.heave_damping_n_s_m * d[:, 0:1]
    b_r, b_u = car.B[:, :4], car.B[:, 4:]
    heave_accel = output_index("heave_accel_m_s2")
    c_a, d_au = car.C[heave_accel], car.D[heave_accel, 4:]  # z'' = c_a x + d_au u (no direct road term)
    tau = p.velocity_estimator_time_constant_s
    a = np.block([[car.A + b_u @ k_x, b_u @ k_v],
                  [(c_a + d_au @ k_x)[None, :], np.array([[d_au @ k_v[:, 0] - 1.0 / tau]])]])
    b = np.vstack([b_r, car.D[heave_accel, :4][None, :]])
    c_y = np.hstack([car.C + car.D[:, 4:] @ k_x, car.D[:, 4:] @ k_v])
    c_u = np.hstack([k_x, k_v])
    c = np.vstack([c_y, c_u])
    dd = np.vstack([car.D[:, :4], np.zeros((4, 4))])
    return StateSpace(a, b, c, dd)


#: Outputs of :func:`modal_skyhook_loop`, in order.
LOOP_OUTPUT_NAMES: tuple[str, ...] = OUTPUT_NAMES + tuple(f"actuator_force_{c}_n" for c in CORNERS)
