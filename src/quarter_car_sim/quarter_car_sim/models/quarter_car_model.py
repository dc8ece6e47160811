"""The MuJoCo quarter-car model: the MJCF asset ``quarter_car.xml`` edited for a car and its corner.

``quarter_car.xml`` (next to this module) is a complete model at nominal values. For a
run it is loaded as a :class:`mujoco.MjSpec`, every value that follows from the corner
geometry (:class:`~quarter_car_sim.models.corner_geometry.CornerGeometry`) and the
vehicle is set on its elements by name, and the spec is compiled:

- :func:`set_corner` -- the double-wishbone corner: arm and upright placement and
  lengths, the masses and inertias of the unsprung parts, the strut mounts, the
  lower-arm end-stop range, the loop-closure and end-stop time constants, the tire
  radius and friction. The corner's elements are found by name (with an optional prefix,
  so that a car with four corners attached under prefixes edits each in turn).
- :func:`set_chassis` -- the body: its mass, its height over the road (the static tire
  deflection), the road under the wheel, the timestep and gravity.

The tire-road contact's solref and solreffriction are calibrated on the compiled model
(mass-normalized), by the backend. Plain Python + mujoco, no ROS.
"""
from __future__ import annotations

import math
from pathlib import Path

import mujoco

from quarter_car_sim.models.corner_geometry import PART_NAMES, CornerGeometry
from suspension_core.vehicle import VehicleParameters

#: The MJCF asset.
MODEL_FILE = Path(__file__).resolve().with_name("quarter_car.xml")


def _rod_inertia(mass_kg: float, length_m: float) -> float:
    """Transverse inertia of a slender rod about its centre [kg m^2] (plus a floor for conditioning)."""
    return mass_kg * length_m ** 2 / 12.0 + 1e-5


def _set_arm(body: mujoco.MjsBody, geom: mujoco.MjsGeom, inner: tuple[float, float], outer: tuple[float, float],
             mass_kg: float) -> tuple[float, float]:
    """An arm hinged to its parent at ``inner``: a rod to ``outer``, its centre of mass half-way.

    Returns the arm's (dy, dz) from ``inner`` to ``outer``.
    """
    body.pos = [0.0, inner[0], inner[1]]
    dy, dz = outer[0] - inner[0], outer[1] - inner[1]
    body.ipos = [0.0, 0.5 * dy, 0.5 * dz]
    body.mass = mass_kg
    ixx = _rod_inertia(mass_kg, math.dist(inner, outer))
    body.inertia = [ixx, 1e-4 * mass_kg, ixx]
    geom.fromto = [0.0, 0.0, 0.0, 0.0, dy, dz]
    return dy, dz


def static_tire_deflection_m(vehicle: VehicleParameters) -> float:
    """The tire's compression under the car's weight at rest, ``(m_s + m_us) g / k_t`` [m]."""
    return (vehicle.sprung_mass_kg + vehicle.unsprung_mass_kg) * vehicle.gravity_m_s2 / vehicle.tire_stiffness_n_m


def set_corner(spec: mujoco.MjSpec, geometry: CornerGeometry, unsprung_mass_kg: float,
               lower_arm_range_rad: tuple[float, float], prefix: str = "") -> None:
    """Set the corner's elements of ``spec`` from its geometry (in place).

    Parameters
    ----------
    spec : mujoco.MjSpec
        A spec of ``quarter_car.xml`` (or one with the corner attached under ``prefix``).
    geometry : CornerGeometry
        Linkage points, mass split, tire, constraint time constants.
    unsprung_mass_kg : float
        The corner's unsprung mass ``m_us``, shared by the parts as ``geometry.mass_fractions`` say.
    lower_arm_range_rad : tuple of float
        Joint-limit range of the lower arm (the end stops at the travel bounds).
    prefix : str
        Prefix of the corner's element names.
    """
    p = geometry.points
    masses = {k: geometry.mass_fractions[k] * unsprung_mass_kg for k in PART_NAMES}
    a_l, b_l, a_u, b_u, w0 = (p["lower_arm_inner_m"], p["lower_arm_outer_m"], p["upper_arm_inner_m"],
                              p["upper_arm_outer_m"], p["wheel_centre_m"])
    r = geometry.tire_radius_m

    def body(name: str) -> mujoco.MjsBody:
        return spec.body(prefix + name)

    def geom(name: str) -> mujoco.MjsGeom:
        return spec.geom(prefix + name)

    spec.site(prefix + "strut_top").pos = [0.0, p["strut_top_m"][0], p["strut_top_m"][1]]
    # Lower arm: hinged to the body at A_l, its outer end B_l carries the upright.
    lower_dy, lower_dz = _set_arm(body("lower_arm"), geom("lower_arm"), a_l, b_l, masses["lower_arm"])
    pivot = spec.joint(prefix + "lower_arm_pivot")
    pivot.range = list(lower_arm_range_rad)
    pivot.solref_limit = [geometry.end_stop_time_constant_s, 1.0]
    spec.site(prefix + "strut_bottom").pos = [0.0, p["strut_bottom_m"][0] - a_l[0], p["strut_bottom_m"][1] - a_l[1]]
    # Upright: from the lower ball joint B_l to the upper one B_u, the wheel on its spindle.
    upright = body("upright")
    upright.pos = [0.0, lower_dy, lower_dz]
    upright_dy, upright_dz = b_u[0] - b_l[0], b_u[1] - b_l[1]
    upright.ipos = [0.0, 0.5 * upright_dy, 0.5 * upright_dz]
    upright.mass = masses["upright"]
    upright_ixx = _rod_inertia(masses["upright"], math.dist(b_l, b_u))
    upright.inertia = [upright_ixx, upright_ixx, 1e-3 * masses["upright"]]
    geom("upright").fromto = [0.0, 0.0, 0.0, 0.0, upright_dy, upright_dz]
    wheel_dy, wheel_dz = w0[0] - b_l[0], w0[1] - b_l[1]
    geom("spindle").fromto = [0.0, 0.0, 0.0, 0.0, wheel_dy, wheel_dz]
    # Wheel and tire: a thick ring about its spin (y) axis.
    wheel = body("wheel")
    wheel.pos = [0.0, wheel_dy, wheel_dz]
    wheel.mass = masses["wheel"]
    wheel_ixx = 0.35 * masses["wheel"] * r ** 2
    wheel.inertia = [wheel_ixx, 0.6 * masses["wheel"] * r ** 2, wheel_ixx]
    geom("tire").size = [r, 0.0, 0.0]
    tire_visual = geom("tire_visual")
    tire_visual.size = [r, tire_visual.size[1], tire_visual.size[2]]
    # Upper arm: hinged to the body at A_u; its outer end B_u is the loop-closing ball joint.
    upper_dy, upper_dz = _set_arm(body("upper_arm"), geom("upper_arm"), a_u, b_u, masses["upper_arm"])
    ball_joint = spec.equality(prefix + "upper_ball_joint")
    data = list(ball_joint.data)
    data[0:3] = [0.0, upper_dy, upper_dz]  # the connect anchor, in the upper arm's frame
    ball_joint.data = data
    ball_joint.solref = [geometry.loop_closure_time_constant_s, 1.0]
    pair = spec.pair(prefix + "tire_road")
    friction = list(pair.friction)
    friction[0:2] = [geometry.friction_coefficient, geometry.friction_coefficient]
    pair.friction = friction
    solimp = list(pair.solimp)
    solimp[0:2] = [geometry.contact_impedance, geometry.contact_impedance]
    pair.solimp = solimp


def set_chassis(spec: mujoco.MjSpec, geometry: CornerGeometry, vehicle: VehicleParameters, timestep_s: float) -> None:
    """Set the body, the road under the wheel and the simulation options of ``spec`` (in place).

    The chassis is placed so that the wheel centre is at height 0 of the chassis frame
    when the tire is compressed by the static load on a road at height 0.
    """
    w0 = geometry.points["wheel_centre_m"]
    spec.option.timestep = timestep_s
    spec.option.gravity = [0.0, 0.0, -vehicle.gravity_m_s2]
    spec.body("road").pos = [0.0, w0[0], 0.0]
    chassis = spec.body("chassis")
    chassis.pos = [0.0, 0.0, geometry.tire_radius_m - static_tire_deflection_m(vehicle) - w0[1]]
    chassis.mass = vehicle.sprung_mass_kg
    chassis.ipos = [0.0, 0.5 * geometry.points["lower_arm_inner_m"][0], chassis.ipos[2]]


def build_model(geometry: CornerGeometry, vehicle: VehicleParameters, lower_arm_range_rad: tuple[float, float],
                timestep_s: float) -> mujoco.MjModel:
    """Compile the quarter car for a vehicle and its corner geometry.

    Parameters
    ----------
    geometry : CornerGeometry
        Linkage, masses, tire, constraint settings.
    vehicle : VehicleParameters
        Masses and gravity.
    lower_arm_range_rad : tuple of float
        Joint-limit range of the lower arm (the end stops).
    timestep_s : float
        MuJoCo timestep.

    Returns
    -------
    mujoco.MjModel
        The compiled model (the tire-road contact still to be calibrated).
    """
    spec = mujoco.MjSpec.from_file(str(MODEL_FILE))
    set_chassis(spec, geometry, vehicle, timestep_s)
    set_corner(spec, geometry, vehicle.unsprung_mass_kg, lower_arm_range_rad)
    return spec.compile()
