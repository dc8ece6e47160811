"""The MuJoCo multi-body quarter car (double wishbone) as a plant backend.

Closer to a real car than the 2-DOF model (docs/plant-model.md):

- the sprung mass ``m_s`` on a vertical slide guide;
- a double-wishbone linkage in the y-z plane: lower and upper arms hinged to the body,
  an upright carrying the wheel (the lower ball joint is a hinge of the kinematic tree,
  the upper one an equality constraint that closes the loop); the wheel moves on an
  arc, camber and track change with travel;
- the strut (spring, damper, actuator) along its own axis between the body and the
  lower arm (a spatial tendon with a motor), whose force is computed before every
  MuJoCo step from the linkage position;
- unsprung parts (wheel, upright, arms) totalling ``m_us``;
- a contact tire (a sphere, one contact point at any camber) of radial stiffness
  ``k_t`` that can leave the road, with lateral friction (the rolling tire's
  ``F_y = -(C_alpha / V) v_slip`` as MuJoCo's viscous friction, saturated at ``mu F_z``);
- the road as a mocap body that follows ``z_r(t)``; end stops at the travel bounds
  (joint limits on the lower arm, after the tables' bump stops);
- an optional payload (:class:`suspension_core.payload.Payload`): its weight as a vertical
  force on the chassis body (``xfrc_applied``), set with the road before every MuJoCo step.

Referring the strut to the wheel
--------------------------------
``deflection_m`` is the wheel-centre travel relative to the body, ``z_def = z_s - z_us``
from the static position, as in the 2-DOF model. The linkage has one degree of freedom
relative to the body, the lower-arm angle ``theta``; the kinematics (solved once, in
closed form, on a fine grid) give ``z_def(theta)`` and the strut length ``L(theta)``,
hence the motion ratio ``MR = dL/dz_def``. The wheel force (positive pushes the chassis
up and the wheel down)::

    F_wheel = F_preload - F_k(z_def) - F_c(z_def') + u

(``F_k``, ``F_c`` linear or from the tables, ``u`` the actuator force referred to the
wheel) is applied as the strut force ``F_strut = F_wheel / MR(z_def)`` (virtual work),
so at the wheel the spring and damper are exactly ``F_k`` and ``F_c`` (slopes ``k`` and
``c`` at 0), whatever the geometry. ``F_preload`` is solved so that static equilibrium
under gravity is at the design position (``z_def = 0``). With ``passive_damper`` the
damper's slope at 0 is the strut tendon's damping (``c / MR(0)^2``, implicit in MuJoCo's
integrator) and only the rest of ``F_c`` is applied explicitly.

Plain Python + numpy + mujoco, no ROS.
"""
from __future__ import annotations

import math
import string
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import mujoco
import numpy as np

from suspension_core.payload import Payload
from quarter_car_sim.plant import DEFAULT_SAMPLE_TIME_S, PlantState, RoadProfile
from suspension_core.tables import SuspensionTables, load_suspension_tables, scalar_curve
from suspension_core.errors import ConfigError
from suspension_core.vehicle import VehicleParameters
from suspension_core.yaml_io import load_yaml_file

_TOP_KEY = "mujoco_quarter_car"
_TEMPLATE = Path(__file__).resolve().with_name("quarter_car.xml")
_POINTS = ("lower_arm_inner_m", "lower_arm_outer_m", "upper_arm_inner_m", "upper_arm_outer_m",
           "wheel_centre_m", "strut_top_m", "strut_bottom_m")
_PARTS = ("wheel", "upright", "lower_arm", "upper_arm")
#: Lower-arm angle range of the kinematic tables, beyond the end stops [rad].
_TABLE_HALF_RANGE_RAD = 0.6
_TABLE_POINTS = 6001


def default_geometry_file() -> Path:
    """``config/vehicle/mujoco_geometry.yaml``: from the current folder or ``$SUSPENSION_ROOT``
    (:func:`suspension_core.paths.resolve_path`), else from the source tree of this module."""
    from suspension_core.errors import ConfigError
    from suspension_core.paths import resolve_path

    relative = Path("config") / "vehicle" / "mujoco_geometry.yaml"
    try:
        return resolve_path(relative, field="geometry_file")
    except ConfigError:
        pass
    here = Path(__file__).resolve()
    for parent in here.parents:
        candidate = parent / relative
        if candidate.is_file():
            return candidate
    raise FileNotFoundError(f"{relative} not found in the current folder, $SUSPENSION_ROOT or above "
                            f"{here.parent}; pass geometry_file=")


# --------------------------------------------------------------------------------------
# Geometry file


@dataclass(frozen=True)
class MujocoGeometry:
    """Geometry and parameters of the multi-body model (``config/vehicle/mujoco_geometry.yaml``).

    Attributes
    ----------
    points : dict[str, tuple[float, float]]
        Linkage points (y, z) [m] in the chassis frame at the design position, keyed by
        the file's names (``lower_arm_inner_m`` ...).
    mass_fractions : dict[str, float]
        Share of ``m_us`` of each unsprung part (``wheel``, ``upright``, ``lower_arm``,
        ``upper_arm``), summing to 1.
    tire_radius_m, tire_radial_damping_n_s_m, tire_lateral_damping_n_s_m : float
        Unloaded radius, radial damping, lateral slip damping (C_alpha / V).
    friction_coefficient, contact_impedance : float
        Tire-road friction mu and the soft-contact impedance d.
    timestep_s, loop_closure_time_constant_s, end_stop_time_constant_s : float
        MuJoCo step and the constraint time constants.
    source : str
        File the geometry came from.
    """

    points: dict[str, tuple[float, float]]
    mass_fractions: dict[str, float]
    tire_radius_m: float
    tire_radial_damping_n_s_m: float
    tire_lateral_damping_n_s_m: float
    friction_coefficient: float
    contact_impedance: float
    timestep_s: float
    loop_closure_time_constant_s: float
    end_stop_time_constant_s: float
    source: str = "<mapping>"

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], source: str | Path = "<mapping>") -> "MujocoGeometry":
        """Validate and build from the ``mujoco_quarter_car:`` block.

        Raises
        ------
        ConfigError
            Naming the first invalid field.
        """
        def block(name: str, keys: tuple[str, ...]) -> Mapping[str, Any]:
            value = data.get(name)
            if not isinstance(value, Mapping):
                raise ConfigError(source, f"{_TOP_KEY}.{name}", "missing or not a mapping")
            unknown = sorted(set(value) - set(keys))
            if unknown:
                raise ConfigError(source, f"{_TOP_KEY}.{name}.{unknown[0]}",
                                  f"unknown field (known: {', '.join(keys)})")
            missing = [k for k in keys if k not in value]
            if missing:
                raise ConfigError(source, f"{_TOP_KEY}.{name}.{missing[0]}", "missing")
            return value

        def number(value: Any, field: str, low: float = -math.inf, low_inclusive: bool = True) -> float:
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ConfigError(source, field, f"expected a finite number, got {value!r}")
            if value < low or (value == low and not low_inclusive):
                raise ConfigError(source, field, f"must be {'>=' if low_inclusive else '>'} {low}, got {value}")
            return float(value)

        if not isinstance(data, Mapping):
            raise ConfigError(source, _TOP_KEY, f"expected a mapping, got {type(data).__name__}")
        unknown = sorted(set(data) - {"linkage", "unsprung_mass_fractions", "tire", "simulation"})
        if unknown:
            raise ConfigError(source, f"{_TOP_KEY}.{unknown[0]}", "unknown field")
        linkage = block("linkage", _POINTS)
        points: dict[str, tuple[float, float]] = {}
        for key in _POINTS:
            field = f"{_TOP_KEY}.linkage.{key}"
            value = linkage[key]
            if not isinstance(value, list) or len(value) != 2:
                raise ConfigError(source, field, f"expected [y, z] in metres, got {value!r}")
            points[key] = (number(value[0], field), number(value[1], field))
        fractions_in = block("unsprung_mass_fractions", _PARTS)
        fractions = {k: number(fractions_in[k], f"{_TOP_KEY}.unsprung_mass_fractions.{k}", 0.0, False)
                     for k in _PARTS}
        if abs(sum(fractions.values()) - 1.0) > 1e-6:
            raise ConfigError(source, f"{_TOP_KEY}.unsprung_mass_fractions",
                              f"must sum to 1, got {sum(fractions.values()):.6g}")
        tire = block("tire", ("radius_m", "radial_damping_n_s_m", "lateral_damping_n_s_m",
                              "friction_coefficient", "contact_impedance"))
        t = f"{_TOP_KEY}.tire."
        impedance = number(tire["contact_impedance"], t + "contact_impedance", 0.0, False)
        if impedance > 0.5:
            raise ConfigError(source, t + "contact_impedance",
                              f"must be <= 0.5 (a large d adds apparent mass to the wheel), got {impedance}")
        sim = block("simulation", ("timestep_s", "loop_closure_time_constant_s", "end_stop_time_constant_s"))
        s = f"{_TOP_KEY}.simulation."
        timestep = number(sim["timestep_s"], s + "timestep_s", 0.0, False)
        constants = {}
        for key in ("loop_closure_time_constant_s", "end_stop_time_constant_s"):
            constants[key] = number(sim[key], s + key, 0.0, False)
            if constants[key] < 2.0 * timestep - 1e-15:
                raise ConfigError(source, s + key, f"must be >= 2 timesteps ({2 * timestep} s), got {constants[key]}")
        geometry = cls(points=points, mass_fractions=fractions,
                       tire_radius_m=number(tire["radius_m"], t + "radius_m", 0.0, False),
                       tire_radial_damping_n_s_m=number(tire["radial_damping_n_s_m"], t + "radial_damping_n_s_m", 0.0),
                       tire_lateral_damping_n_s_m=number(tire["lateral_damping_n_s_m"],
                                                         t + "lateral_damping_n_s_m", 0.0),
                       friction_coefficient=number(tire["friction_coefficient"], t + "friction_coefficient", 0.0,
                                                   False),
                       contact_impedance=impedance, timestep_s=timestep,
                       loop_closure_time_constant_s=constants["loop_closure_time_constant_s"],
                       end_stop_time_constant_s=constants["end_stop_time_constant_s"], source=str(source))
        try:
            solve_linkage(geometry, 0.0)
        except ValueError as exc:
            raise ConfigError(source, f"{_TOP_KEY}.linkage", str(exc)) from None
        return geometry


def load_mujoco_geometry(path: str | Path | None = None) -> MujocoGeometry:
    """Load :class:`MujocoGeometry` from a YAML file (default: ``config/vehicle/mujoco_geometry.yaml``).

    Raises
    ------
    ConfigError
        The file cannot be read or a field is invalid (the message names it).
    """
    path = default_geometry_file() if path is None else Path(path)
    data = load_yaml_file(path)
    if not isinstance(data, Mapping) or _TOP_KEY not in data:
        raise ConfigError(path, _TOP_KEY, f"missing top-level '{_TOP_KEY}:' block")
    return MujocoGeometry.from_mapping(data[_TOP_KEY], source=path)


# --------------------------------------------------------------------------------------
# Planar linkage kinematics (closed form)


def _rotate(angle_rad: float, y: float, z: float) -> tuple[float, float]:
    """Rotate (y, z) about the x axis (positive turns y towards z)."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return c * y - s * z, s * y + c * z


@dataclass(frozen=True)
class LinkagePose:
    """Linkage position for one lower-arm angle (chassis frame, (y, z) in metres).

    Attributes
    ----------
    lower_arm_rad, upright_rad, upper_arm_rad : float
        Absolute rotations about x from the design position (the upright's is the
        camber change with the opposite sign: positive tilts its top inwards).
    wheel_centre_m, upper_ball_joint_m : tuple[float, float]
        Wheel centre and upper ball joint.
    deflection_m : float
        ``z_def`` = minus the wheel-centre rise relative to the body.
    strut_length_m : float
        Distance between the strut mounts.
    """

    lower_arm_rad: float
    upright_rad: float
    upper_arm_rad: float
    wheel_centre_m: tuple[float, float]
    upper_ball_joint_m: tuple[float, float]
    deflection_m: float
    strut_length_m: float


def solve_linkage(geometry: MujocoGeometry, lower_arm_rad: float) -> LinkagePose:
    """Close the four-bar loop for a lower-arm angle (the branch of the design position).

    Raises
    ------
    ValueError
        The loop cannot be closed at that angle.
    """
    p = geometry.points
    a_l, b_l0, a_u, b_u0 = p["lower_arm_inner_m"], p["lower_arm_outer_m"], p["upper_arm_inner_m"], p["upper_arm_outer_m"]
    dy, dz = _rotate(lower_arm_rad, b_l0[0] - a_l[0], b_l0[1] - a_l[1])
    b_l = (a_l[0] + dy, a_l[1] + dz)
    r_upper = math.dist(a_u, b_u0)
    r_upright = math.dist(b_l0, b_u0)
    # Upper ball joint: intersection of the circle about A_u and the circle about B_l.
    d = math.dist(a_u, b_l)
    if d <= 1e-9 or d > r_upper + r_upright or d < abs(r_upper - r_upright):
        raise ValueError(f"linkage cannot close at lower-arm angle {lower_arm_rad:.4f} rad")
    a = (r_upper ** 2 - r_upright ** 2 + d ** 2) / (2.0 * d)
    h = math.sqrt(max(r_upper ** 2 - a ** 2, 0.0))
    ey, ez = (b_l[0] - a_u[0]) / d, (b_l[1] - a_u[1]) / d
    my, mz = a_u[0] + a * ey, a_u[1] + a * ez
    candidates = [(my - h * ez, mz + h * ey), (my + h * ez, mz - h * ey)]
    # The design branch: same side of the line A_u-B_l as at the design position.
    def side(q: tuple[float, float], base: tuple[float, float]) -> float:
        return (base[0] - a_u[0]) * (q[1] - a_u[1]) - (base[1] - a_u[1]) * (q[0] - a_u[0])
    design_side = math.copysign(1.0, side(b_u0, b_l0))
    b_u = next((c for c in candidates if math.copysign(1.0, side(c, b_l)) == design_side), candidates[0])
    upright = (math.atan2(b_u[1] - b_l[1], b_u[0] - b_l[0]) - math.atan2(b_u0[1] - b_l0[1], b_u0[0] - b_l0[0]))
    upper = (math.atan2(b_u[1] - a_u[1], b_u[0] - a_u[0]) - math.atan2(b_u0[1] - a_u[1], b_u0[0] - a_u[0]))
    w0 = p["wheel_centre_m"]
    wy, wz = _rotate(upright, w0[0] - b_l0[0], w0[1] - b_l0[1])
    wheel = (b_l[0] + wy, b_l[1] + wz)
    s_t, s_b0 = p["strut_top_m"], p["strut_bottom_m"]
    sy, sz = _rotate(lower_arm_rad, s_b0[0] - a_l[0], s_b0[1] - a_l[1])
    strut = math.dist(s_t, (a_l[0] + sy, a_l[1] + sz))
    return LinkagePose(lower_arm_rad=lower_arm_rad, upright_rad=upright, upper_arm_rad=upper, wheel_centre_m=wheel,
                       upper_ball_joint_m=b_u, deflection_m=-(wheel[1] - w0[1]), strut_length_m=strut)


class LinkageTable:
    """The linkage solved on a uniform grid of lower-arm angles, for fast scalar lookup.

    Attributes
    ----------
    angle_rad, deflection_m, strut_length_m, camber_rad, track_change_m : numpy.ndarray
        Grid of lower-arm angles and, at each, z_def, the strut length, the camber change
        and the wheel-centre lateral displacement.
    deflection_per_rad : numpy.ndarray
        dz_def/dtheta.
    inverse_motion_ratio : numpy.ndarray
        dz_def/dL (1 / motion ratio).
    """

    def __init__(self, geometry: MujocoGeometry, half_range_rad: float = _TABLE_HALF_RANGE_RAD,
                 points: int = _TABLE_POINTS) -> None:
        angles = np.linspace(-half_range_rad, half_range_rad, points)
        poses = []
        for angle in angles:
            try:
                poses.append(solve_linkage(geometry, float(angle)))
            except ValueError:
                poses.append(None)
        valid = np.array([pose is not None for pose in poses])
        # Keep the contiguous stretch around the design position.
        centre = points // 2
        lo, hi = centre, centre
        while lo > 0 and valid[lo - 1]:
            lo -= 1
        while hi < points - 1 and valid[hi + 1]:
            hi += 1
        poses = poses[lo:hi + 1]
        self.angle_rad = angles[lo:hi + 1]
        self.deflection_m = np.array([pose.deflection_m for pose in poses])
        self.strut_length_m = np.array([pose.strut_length_m for pose in poses])
        self.camber_rad = -np.array([pose.upright_rad for pose in poses])
        w0 = geometry.points["wheel_centre_m"]
        self.track_change_m = np.array([pose.wheel_centre_m[0] - w0[0] for pose in poses])
        self.deflection_per_rad = np.gradient(self.deflection_m, self.angle_rad)
        length_per_rad = np.gradient(self.strut_length_m, self.angle_rad)
        if np.any(self.deflection_per_rad >= 0.0) or np.any(length_per_rad >= 0.0):
            # Restrict to the monotonic stretch around the design position.
            ok = (self.deflection_per_rad < 0.0) & (length_per_rad < 0.0)
            lo, hi = centre - lo, centre - lo
            while lo > 0 and ok[lo - 1]:
                lo -= 1
            while hi < len(ok) - 1 and ok[hi + 1]:
                hi += 1
            for name in ("angle_rad", "deflection_m", "strut_length_m", "camber_rad", "track_change_m",
                         "deflection_per_rad"):
                setattr(self, name, getattr(self, name)[lo:hi + 1])
            length_per_rad = length_per_rad[lo:hi + 1]
        if not (len(self.angle_rad) > 10 and np.all(self.deflection_per_rad < 0.0) and np.all(length_per_rad < 0.0)):
            raise ValueError("the wheel must rise and the strut shorten as the lower arm turns up "
                             "(check the linkage points)")
        self.inverse_motion_ratio = self.deflection_per_rad / length_per_rad
        self._a0 = float(self.angle_rad[0])
        self._inv_h = 1.0 / float(self.angle_rad[1] - self.angle_rad[0])
        self._last = len(self.angle_rad) - 2
        self._defl = self.deflection_m.tolist()
        self._dpr = self.deflection_per_rad.tolist()
        self._imr = self.inverse_motion_ratio.tolist()

    def angle_for_deflection(self, deflection_m: float) -> float:
        """Lower-arm angle at a deflection (inverse lookup).

        Raises
        ------
        ValueError
            The deflection is outside the linkage's range.
        """
        if not self.deflection_m[-1] <= deflection_m <= self.deflection_m[0]:
            raise ValueError(f"deflection {deflection_m} m outside the linkage range "
                             f"[{self.deflection_m[-1]:.4f}, {self.deflection_m[0]:.4f}] m")
        return float(np.interp(deflection_m, self.deflection_m[::-1], self.angle_rad[::-1]))

    def lookup(self, angle_rad: float) -> tuple[float, float, float]:
        """``(z_def, dz_def/dtheta, dz_def/dL)`` at a lower-arm angle (linear interpolation, plain floats)."""
        x = (angle_rad - self._a0) * self._inv_h
        i = int(x)
        if i < 0:
            i = 0
        elif i > self._last:
            i = self._last
        f = x - i
        d, g, r = self._defl, self._dpr, self._imr
        return (d[i] + f * (d[i + 1] - d[i]), g[i] + f * (g[i + 1] - g[i]), r[i] + f * (r[i + 1] - r[i]))


# --------------------------------------------------------------------------------------
# MJCF


def _rod_inertia(mass_kg: float, length_m: float) -> float:
    return mass_kg * length_m ** 2 / 12.0 + 1e-5


def build_mjcf(geometry: MujocoGeometry, vehicle: VehicleParameters, lower_arm_range_rad: tuple[float, float],
               timestep_s: float) -> str:
    """Fill the MJCF template (``models/quarter_car.xml``) for a car and its geometry.

    Parameters
    ----------
    geometry : MujocoGeometry
        Linkage, masses, tire, constraint settings.
    vehicle : VehicleParameters
        Masses and gravity.
    lower_arm_range_rad : tuple of float
        Joint-limit range of the lower arm (the end stops).
    timestep_s : float
        MuJoCo timestep.

    Returns
    -------
    str
        The MJCF text (the tire-road contact still to be calibrated on the compiled model).
    """
    p = geometry.points
    m_us = vehicle.unsprung_mass_kg
    masses = {k: geometry.mass_fractions[k] * m_us for k in _PARTS}
    a_l, b_l, a_u, b_u, w0 = (p["lower_arm_inner_m"], p["lower_arm_outer_m"], p["upper_arm_inner_m"],
                              p["upper_arm_outer_m"], p["wheel_centre_m"])
    static_tire_deflection = (vehicle.sprung_mass_kg + m_us) * vehicle.gravity_m_s2 / vehicle.tire_stiffness_n_m
    lower_len, upper_len, upright_len = math.dist(a_l, b_l), math.dist(a_u, b_u), math.dist(b_l, b_u)
    r = geometry.tire_radius_m
    values = {
        "timestep_s": repr(timestep_s), "gravity_m_s2": repr(vehicle.gravity_m_s2),
        "wheel_y_m": w0[0], "wheel_centre_height_m": r - static_tire_deflection - w0[1],
        "sprung_mass_kg": vehicle.sprung_mass_kg, "chassis_com_y_m": 0.5 * a_l[0],
        "strut_top_y_m": p["strut_top_m"][0], "strut_top_z_m": p["strut_top_m"][1],
        "lower_inner_y_m": a_l[0], "lower_inner_z_m": a_l[1],
        "lower_arm_min_rad": lower_arm_range_rad[0], "lower_arm_max_rad": lower_arm_range_rad[1],
        "end_stop_tc_s": geometry.end_stop_time_constant_s,
        "lower_arm_dy_m": b_l[0] - a_l[0], "lower_arm_dz_m": b_l[1] - a_l[1],
        "lower_arm_com_y_m": 0.5 * (b_l[0] - a_l[0]), "lower_arm_com_z_m": 0.5 * (b_l[1] - a_l[1]),
        "lower_arm_kg": masses["lower_arm"], "lower_arm_ixx": _rod_inertia(masses["lower_arm"], lower_len),
        "lower_arm_iyy": 1e-4 * masses["lower_arm"],
        "strut_bottom_dy_m": p["strut_bottom_m"][0] - a_l[0], "strut_bottom_dz_m": p["strut_bottom_m"][1] - a_l[1],
        "upright_com_y_m": 0.5 * (b_u[0] - b_l[0]), "upright_com_z_m": 0.5 * (b_u[1] - b_l[1]),
        "upright_kg": masses["upright"], "upright_ixx": _rod_inertia(masses["upright"], upright_len),
        "upright_izz": 1e-3 * masses["upright"],
        "upright_dy_m": b_u[0] - b_l[0], "upright_dz_m": b_u[1] - b_l[1],
        "wheel_dy_m": w0[0] - b_l[0], "wheel_dz_m": w0[1] - b_l[1],
        # Wheel and tire: a thick ring about its spin (y) axis.
        "wheel_kg": masses["wheel"], "wheel_ixx": 0.35 * masses["wheel"] * r ** 2,
        "wheel_iyy": 0.6 * masses["wheel"] * r ** 2, "tire_radius_m": r,
        "upper_inner_y_m": a_u[0], "upper_inner_z_m": a_u[1],
        "upper_arm_dy_m": b_u[0] - a_u[0], "upper_arm_dz_m": b_u[1] - a_u[1],
        "upper_arm_com_y_m": 0.5 * (b_u[0] - a_u[0]), "upper_arm_com_z_m": 0.5 * (b_u[1] - a_u[1]),
        "upper_arm_kg": masses["upper_arm"], "upper_arm_ixx": _rod_inertia(masses["upper_arm"], upper_len),
        "upper_arm_iyy": 1e-4 * masses["upper_arm"],
        "loop_tc_s": geometry.loop_closure_time_constant_s,
        "friction": geometry.friction_coefficient, "tire_d": geometry.contact_impedance,
    }
    text = {k: (v if isinstance(v, str) else repr(float(v))) for k, v in values.items()}
    return string.Template(_TEMPLATE.read_text(encoding="utf-8")).substitute(text)


# --------------------------------------------------------------------------------------
# Backend


class MujocoBackend:
    """MuJoCo double-wishbone quarter car behind the :class:`~quarter_car_sim.plant.PlantBackend` interface.

    Parameters
    ----------
    vehicle : VehicleParameters
        Masses, k, c, k_t, travel bounds, gravity.
    road : RoadProfile
        Road under the tire.
    sample_time_s : float
        Sample period [s]; it is split into MuJoCo steps of the geometry's ``timestep_s``
        (rounded to a whole number of steps).
    tables : object, str, Path or None
        Nonlinear spring/damper tables (see :mod:`suspension_core.tables`) or a table file;
        None: the linear ``k`` and ``c``.
    passive_damper : bool
        Add the damper ``F_c`` in parallel with the actuator (the passive car); by default
        the actuator replaces it, as in the 2-DOF backend.
    geometry_file : str, Path or None
        Geometry YAML (default ``config/vehicle/mujoco_geometry.yaml``).
    timestep_s : float or None
        Overrides the geometry's MuJoCo step (accuracy studies).
    payload : Payload or None
        Weight put on the chassis during the run (None: none).

    Attributes
    ----------
    model, data : mujoco.MjModel, mujoco.MjData
        The compiled model and its state.
    linkage : LinkageTable
        The kinematics (motion ratio, camber, track against deflection).
    static_wheel_preload_n, static_strut_force_n : float
        Spring preload at the wheel and strut force at static equilibrium.
    """

    name = "mujoco"

    def __init__(self, vehicle: VehicleParameters, road: RoadProfile, *, sample_time_s: float = DEFAULT_SAMPLE_TIME_S,
                 tables: Any = None, passive_damper: bool = False, geometry_file: str | Path | None = None,
                 timestep_s: float | None = None, payload: Payload | None = None) -> None:
        if not (math.isfinite(sample_time_s) and sample_time_s > 0.0):
            raise ValueError(f"sample_time_s must be > 0, got {sample_time_s}")
        if isinstance(tables, (str, Path)):
            tables = load_suspension_tables(tables)
        self.vehicle = vehicle
        self.road = road
        self.payload = payload
        self.tables = tables
        self.passive_damper = bool(passive_damper)
        self.geometry = load_mujoco_geometry(geometry_file)
        step = self.geometry.timestep_s if timestep_s is None else float(timestep_s)
        if not (math.isfinite(step) and 0.0 < step <= sample_time_s):
            raise ValueError(f"timestep_s must be in (0, sample_time_s], got {step}")
        self.sample_time_s = float(sample_time_s)
        self.substeps = max(1, round(sample_time_s / step))
        self.timestep_s = self.sample_time_s / self.substeps
        self.travel_min_m = vehicle.deflection_min_m
        self.travel_max_m = vehicle.deflection_max_m
        try:
            self.linkage = LinkageTable(self.geometry)
            limits = (self.linkage.angle_for_deflection(self.travel_max_m),
                      self.linkage.angle_for_deflection(self.travel_min_m))
        except ValueError as exc:
            raise ConfigError(self.geometry.source, f"{_TOP_KEY}.linkage", str(exc)) from None
        self.lower_arm_range_rad = limits
        xml = build_mjcf(self.geometry, vehicle, limits, self.timestep_s)
        self.model = mujoco.MjModel.from_xml_string(xml)
        self.data = mujoco.MjData(self.model)
        m = self.model
        self._slide = m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "chassis_guide")]
        self._arm = m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "lower_arm_pivot")]
        self._arm_dof = m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "lower_arm_pivot")]
        self._wheel_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "wheel")
        self._chassis_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "chassis")
        self._road_mocap = m.body_mocapid[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "road")]
        self._calibrate_tire()
        self._bind_views()
        self._road_z0 = float(m.body_pos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "road")][2])
        self._wheel_z0 = 0.0
        self._k = vehicle.spring_stiffness_n_m
        self._c = vehicle.damping_n_s_m
        if isinstance(tables, SuspensionTables):
            # Plain-float curves: numpy's per-call overhead would dominate the step.
            self._spring = scalar_curve(tables.spring_deflection_m, tables.spring_force_table_n)
            self._damper = scalar_curve(tables.damper_rate_m_s, tables.damper_force_table_n)
        elif tables is not None:  # any object with the two force methods, relative to static
            spring0, damper0 = float(tables.spring_force_n(0.0)), float(tables.damper_force_n(0.0))
            self._spring = lambda x: float(tables.spring_force_n(x)) - spring0
            self._damper = lambda v: float(tables.damper_force_n(v)) - damper0
        else:
            self._spring = None
            self._damper = None
        # The passive damper's slope at 0 (c) as the strut tendon's damping, which MuJoCo's
        # implicitfast integrator treats implicitly: an explicit damper evaluated at the
        # start of each 1 ms step would act like a wheel mass c dt / 2 lighter (+1 % on the
        # wheel-hop frequency). Only the nonlinear remainder is applied explicitly.
        mr0 = 1.0 / self.linkage.lookup(0.0)[2]
        self._tendon_damping = self._c / mr0 ** 2 if self.passive_damper else 0.0
        m.tendon_damping[0] = self._tendon_damping
        self.static_wheel_preload_n = 0.0
        self.static_strut_force_n = self._solve_preload()
        self._force_n = 0.0
        self._ctrl_end_n = self.static_strut_force_n
        self._inv_mr = self.linkage.lookup(0.0)[2]
        self._rate = 0.0

    # -- set-up ---------------------------------------------------------------------------

    def _calibrate_tire(self) -> None:
        """Turn k_t and the tire dampings into MuJoCo's mass-normalized soft-contact parameters."""
        m, g = self.model, self.geometry
        inv_weight = float(m.body_invweight0[self._wheel_body, 0])  # the contact's diagApprox
        scale = (1.0 - g.contact_impedance) * inv_weight
        m.pair_solref[0] = [-self.vehicle.tire_stiffness_n_m * scale, -g.tire_radial_damping_n_s_m * scale]
        m.pair_solreffriction[0] = [-1.0, -g.tire_lateral_damping_n_s_m * scale]

    def _place_at_design(self, road_height_m: float) -> None:
        """Design position (static equilibrium) shifted to a road height, at rest."""
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        d.qpos[self._slide] = road_height_m
        d.mocap_pos[self._road_mocap, 2] = self._road_z0 + road_height_m
        mujoco.mj_forward(m, d)

    def _solve_preload(self) -> float:
        """Strut force for static equilibrium at the design position (qacc = 0)."""
        m, d = self.model, self.data
        self._place_at_design(0.0)
        self._wheel_z0 = float(d.xpos[self._wheel_body, 2])
        qacc = []
        for force in (0.0, 1000.0):
            d.ctrl[0] = force
            mujoco.mj_forward(m, d)
            qacc.append(d.qacc.copy())
        slope = (qacc[1] - qacc[0]) / 1000.0
        strut = float(-np.dot(slope, qacc[0]) / np.dot(slope, slope))
        d.ctrl[0] = strut
        mujoco.mj_forward(m, d)
        self.static_residual_accel_m_s2 = float(np.max(np.abs(d.qacc)))
        _, _, inv_mr = self.linkage.lookup(0.0)
        self.static_wheel_preload_n = strut / inv_mr  # T dL = F dz_def (virtual work)
        return strut

    # -- stepping -------------------------------------------------------------------------

    def _bind_views(self) -> None:
        """Cache numpy views of the MjData arrays used every step (attribute access costs)."""
        d = self.data
        self._qpos, self._qvel, self._qacc = d.qpos, d.qvel, d.qacc
        self._ctrl = d.ctrl  # (efc arrays change size with the active constraints: not cached)
        self._wheel_xpos = d.xpos[self._wheel_body]
        self._road_pos = d.mocap_pos[self._road_mocap]
        self._chassis_xfrc = d.xfrc_applied[self._chassis_body]  # (force, torque) at the body's centre of mass
        self._lookup = self.linkage.lookup

    def _strut_force_n(self, force_n: float) -> float:
        """Strut force (along the strut, positive extends) for the current position and velocity.

        Also keeps ``dz_def/dL`` and ``z_def'`` of that position for the caller.
        """
        deflection, per_rad, inv_mr = self._lookup(self._qpos.item(self._arm))
        rate = per_rad * self._qvel.item(self._arm_dof)
        self._inv_mr = inv_mr
        self._rate = rate
        spring = self._k * deflection if self._spring is None else self._spring(deflection)
        if self.passive_damper:
            damper = self._c * rate if self._damper is None else self._damper(rate)
            # The strut tendon's own damping (implicit in MuJoCo) already gives b_L MR^2 rate.
            spring += damper - self._tendon_damping * rate / (inv_mr * inv_mr)
        return (self.static_wheel_preload_n - spring + force_n) * inv_mr

    def _set_inputs(self, time_s: float) -> None:
        """Road height and payload force at ``time_s`` (held over the next MuJoCo step)."""
        self._road_pos[2] = self._road_z0 + self.road.height_m(time_s)
        if self.payload is not None:
            self._chassis_xfrc[2] = self.payload.force_n(time_s, self.vehicle.gravity_m_s2)

    def reset(self) -> PlantState:
        """Static equilibrium at t = 0 on the road's initial height (zero actuator force).

        The equilibrium is the unloaded one: a payload already on at t = 0 starts to
        compress the suspension from there.
        """
        self._k_index = 0
        self._force_n = 0.0
        self._place_at_design(float(self.road.height_m(0.0)))
        self._set_inputs(0.0)
        self._ctrl_end_n = self.data.ctrl[0] = self._strut_force_n(0.0)
        mujoco.mj_forward(self.model, self.data)
        return self._state()

    def step(self, force_n: float) -> PlantState:
        """Advance one sample under the actuator force ``force_n`` (referred to the wheel).

        The force is held over the sample; the spring and damper are re-evaluated before
        every MuJoCo step. The road (and the payload force) is set at each step's start
        time, so that a road step at a sample boundary acts from that sample on.
        """
        m, d = self.model, self.data
        u = float(force_n)
        if not math.isfinite(u):
            raise ValueError(f"force_n must be finite, got {force_n}")
        k0 = self._k_index * self.substeps
        h = self.timestep_s
        ctrl = self._ctrl
        # The position/velocity stages of the first step were done at the end of the last
        # sample, with the strut force for the last actuator force: only u has changed.
        ctrl[0] = self._ctrl_end_n + (u - self._force_n) * self._inv_mr
        self._force_n = u
        mujoco.mj_step2(m, d)
        for j in range(1, self.substeps):
            self._set_inputs((k0 + j) * h)
            mujoco.mj_step1(m, d)
            ctrl[0] = self._strut_force_n(u)
            mujoco.mj_step2(m, d)
        self._k_index += 1
        # Bring the derived quantities (positions, contact, acceleration) to the new state.
        self._set_inputs(self._k_index * self.sample_time_s)
        mujoco.mj_step1(m, d)
        self._ctrl_end_n = ctrl[0] = self._strut_force_n(u)
        mujoco.mj_forwardSkip(m, d, mujoco.mjtStage.mjSTAGE_VEL, 0)
        return self._state()

    def _state(self) -> PlantState:
        d = self.data
        z_s = self._qpos.item(self._slide)
        z_us = self._wheel_xpos.item(2) - self._wheel_z0
        deflection = z_s - z_us
        # One sphere-box contact, elliptic cone: its 3 rows come last, the normal first.
        tire = d.efc_force.item(d.nefc - 3) if d.ncon else 0.0
        return PlantState(self._k_index * self.sample_time_s, deflection, self._rate, self._qacc.item(self._slide),
                          z_s, z_us, self._road_pos.item(2) - self._road_z0, tire if tire > 0.0 else 0.0,
                          tire > 0.0, deflection <= self.travel_min_m or deflection >= self.travel_max_m)

    # -- diagnostics ----------------------------------------------------------------------

    def wheel_pose(self) -> dict[str, float]:
        """Camber change [rad] and track change [m] of the current position (from the kinematics)."""
        angle = float(self.data.qpos[self._arm])
        return {"camber_rad": float(np.interp(angle, self.linkage.angle_rad, self.linkage.camber_rad)),
                "track_change_m": float(np.interp(angle, self.linkage.angle_rad, self.linkage.track_change_m))}

    def tire_lateral_force_n(self) -> float:
        """Lateral (y) force of the road on the tire [N] (0 when airborne)."""
        d = self.data
        if not d.ncon:
            return 0.0
        local = np.zeros(6)
        mujoco.mj_contactForce(self.model, d, 0, local)
        frame = d.contact.frame[0].reshape(3, 3)  # rows: normal, tangent 1, tangent 2 (world)
        # The force acts on geom2 (the road) from geom1 (the tire): flip for the force on the tire.
        return float(-(frame.T @ local[:3])[1])

    def loop_closure_error_m(self) -> float:
        """Distance between the two halves of the upper ball joint (the equality's residual)."""
        d = self.data
        eq = [i for i in range(d.nefc) if d.efc_type[i] == mujoco.mjtConstraint.mjCNSTR_EQUALITY]
        return float(np.linalg.norm(d.efc_pos[eq])) if eq else 0.0


@dataclass(frozen=True)
class Mode:
    """A vibration mode: undamped natural frequency and damping ratio."""

    frequency_hz: float
    damping_ratio: float


def small_signal_modes(backend: MujocoBackend, eps: float = 1e-6, max_frequency_hz: float = 200.0) -> list[Mode]:
    """Modes of the model linearized about static equilibrium (finite differences).

    ``mjd_transitionFD`` gives the one-step map at fixed strut force; the strut law
    (spring, damper from the linkage position) is closed around it with its own
    finite-difference gain, and the one-step eigenvalues are mapped to continuous time.

    Parameters
    ----------
    backend : MujocoBackend
        The model (it is reset before and after).
    eps : float
        Finite-difference step.
    max_frequency_hz : float
        Modes above this are left out (the loop-closure constraint's stabilization).

    Returns
    -------
    list of Mode
        The underdamped modes, sorted by frequency (overdamped poles are left out).
    """
    m, d = backend.model, backend.data
    backend.reset()
    nv = m.nv
    a = np.zeros((2 * nv, 2 * nv))
    b = np.zeros((2 * nv, m.nu))
    mujoco.mjd_transitionFD(m, d, eps, True, a, b, None, None)
    gain = np.zeros((m.nu, 2 * nv))
    for index, column in ((backend._arm, backend._arm_dof), (None, nv + backend._arm_dof)):
        plus, minus = [], []
        for sign, out in ((1.0, plus), (-1.0, minus)):
            if index is not None:
                d.qpos[index] += sign * eps
            else:
                d.qvel[backend._arm_dof] += sign * eps
            out.append(backend._strut_force_n(0.0))
            if index is not None:
                d.qpos[index] -= sign * eps
            else:
                d.qvel[backend._arm_dof] -= sign * eps
        gain[0, column] = (plus[0] - minus[0]) / (2 * eps)
    eigenvalues = np.linalg.eigvals(a + b @ gain)
    backend.reset()
    s = np.log(eigenvalues.astype(complex)) / backend.timestep_s
    modes = [Mode(frequency_hz=float(abs(x) / (2 * math.pi)), damping_ratio=float(-x.real / abs(x)))
             for x in s if x.imag > 1e-6 and abs(x) / (2 * math.pi) < max_frequency_hz]
    return sorted(modes, key=lambda mode: mode.frequency_hz)


def two_dof_linear_modes(vehicle: VehicleParameters, damping_n_s_m: float) -> list[Mode]:
    """Body and wheel-hop modes of the linear 2-DOF car (the reference of the consistency checks)."""
    ms, mus, k, kt, c = (vehicle.sprung_mass_kg, vehicle.unsprung_mass_kg, vehicle.spring_stiffness_n_m,
                         vehicle.tire_stiffness_n_m, damping_n_s_m)
    a = np.array([[0.0, 1.0, 0.0, 0.0],
                  [-k / ms, -c / ms, k / ms, c / ms],
                  [0.0, 0.0, 0.0, 1.0],
                  [k / mus, c / mus, -(k + kt) / mus, -c / mus]])
    s = np.linalg.eigvals(a)
    return sorted((Mode(float(abs(x) / (2 * math.pi)), float(-x.real / abs(x))) for x in s if x.imag > 0),
                  key=lambda mode: mode.frequency_hz)
