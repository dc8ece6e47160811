"""Full-vehicle parameters: a rigid chassis on four corners, from a YAML file in ``config/vehicle/``.

The chassis heaves, pitches and rolls; each wheel moves vertically (the 7-DOF model of
:mod:`suspension_core.seven_dof`). Longitudinal, lateral and yaw motion are held. Axes and
signs follow ISO 8855: x forward, y to the left, z up; pitch > 0 lowers the nose, roll > 0
raises the left side. Positions along the car are measured from the front axle; the centre
of gravity lies on the car's centre plane.

Each corner carries the quarter-car values (:class:`suspension_core.vehicle.VehicleParameters`,
``docs/method.md`` Section 1), and :func:`corner_vehicle` gives a corner as a quarter car, so
the quarter-car controllers can be designed per corner. The shipped car is
``config/vehicle/renault_scenic_full.yaml``; ``docs/full-vehicle.md`` says where each value
comes from. Plain Python, no ROS.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from suspension_core.errors import ConfigError
from suspension_core.fields import MappingFields, refuse_unknown_fields
from suspension_core.vehicle import VehicleParameters
from suspension_core.yaml_io import load_yaml_block

#: The corners, in the order of every per-corner array (inputs, outputs, states).
CORNERS: tuple[str, ...] = ("front_left", "front_right", "rear_left", "rear_right")
#: Each corner's namespace by default: its topics and its controller node go under it
#: (``/front_left/suspension/measurement``, ``-r __ns:=/front_left``).
DEFAULT_CORNER_NAMESPACES: tuple[str, ...] = tuple(f"/{corner}" for corner in CORNERS)


def corner_namespaces_problem(namespaces: Any) -> str:
    """What is wrong with ``namespaces`` as the four corners' namespaces, in :data:`CORNERS` order ("" if nothing).

    Four absolute namespaces, each ending in its corner's name (``/front_left``,
    ``/car2/front_left``), so that the order cannot route a corner's commands to another.
    """
    if not isinstance(namespaces, (list, tuple)) or len(namespaces) != len(CORNERS):
        count = len(namespaces) if isinstance(namespaces, (list, tuple)) else type(namespaces).__name__
        return f"expected {len(CORNERS)} namespaces ({', '.join(CORNERS)}), got {count}"
    for corner, namespace in zip(CORNERS, namespaces):
        parts = namespace.split("/") if isinstance(namespace, str) else []
        if not parts or parts[0] != "" or "" in parts[1:-1] or namespace.rstrip("/").split("/")[-1] != corner \
                or any(c.isspace() for c in namespace):
            return (f"the {corner} corner's namespace must be absolute and end in {corner!r} "
                    f"(e.g. /{corner}), got {namespace!r}")
    return ""


def corner_topic(namespace: str, topic: str) -> str:
    """A corner's ``topic`` (relative, e.g. ``suspension/measurement``) in its ``namespace``."""
    return f"{namespace.rstrip('/')}/{topic}"

#: Largest difference allowed between a corner's stated sprung mass and the share the centre of
#: gravity implies, and between the corners' sum and ``sprung_mass_kg``, as a fraction of the
#: sprung mass: 0.2 % (2.5 kg of the shipped 1260 kg) lets the file round to 0.1 kg and refuses
#: a corner copied from another axle or a sprung mass changed without its corners.
SPRUNG_MASS_TOLERANCE = 0.002

_TOP_KEY = "full_vehicle"


@dataclass(frozen=True)
class CornerParameters:
    """One corner: the quarter-car values at that wheel, SI units.

    Attributes
    ----------
    name : str
        One of :data:`CORNERS`.
    sprung_mass_kg : float
        The corner's share of the sprung mass, as stated in the file (checked against the
        share the centre of gravity implies, :meth:`FullVehicleParameters.corner_sprung_mass_kg`).
    unsprung_mass_kg, spring_stiffness_n_m, damping_n_s_m, tire_stiffness_n_m : float
        m_us, k, c and k_t, referred to the wheel.
    deflection_min_m, deflection_max_m : float
        Travel bounds of the deflection from static equilibrium (min < 0 < max).
    """

    name: str
    sprung_mass_kg: float
    unsprung_mass_kg: float
    spring_stiffness_n_m: float
    damping_n_s_m: float
    tire_stiffness_n_m: float
    deflection_min_m: float
    deflection_max_m: float


@dataclass(frozen=True)
class FullVehicleParameters:
    """A rigid chassis on four corners, linearized about static equilibrium, SI units.

    Attributes
    ----------
    name : str
        Label of the car.
    wheelbase_m, front_track_m, rear_track_m : float
        L, t_f and t_r.
    cg_from_front_axle_m : float
        a, the distance of the sprung mass' centre of gravity behind the front axle (0 < a < L).
    cg_height_m : float
        Height of the centre of gravity above the ground at rest (for load transfer; the
        vertical 7-DOF model does not use it).
    sprung_mass_kg : float
        m_s, the chassis.
    pitch_inertia_kg_m2, roll_inertia_kg_m2 : float
        I_yy and I_xx of the sprung mass about axes through its centre of gravity.
    corners : tuple of CornerParameters
        In the order of :data:`CORNERS`.
    front_anti_roll_bar_n_m_rad, rear_anti_roll_bar_n_m_rad : float
        Roll stiffness of each axle's anti-roll bar [N m/rad], referred to the wheel travel:
        the bar's moment is ``K (z_def_left - z_def_right) / track``. 0: no bar.
    seat_from_front_axle_m, seat_left_of_centre_m : float
        The seat where the 7-DOF model gives the vertical acceleration.
    gravity_m_s2 : float
        Gravitational acceleration.
    """

    name: str
    wheelbase_m: float
    front_track_m: float
    rear_track_m: float
    cg_from_front_axle_m: float
    cg_height_m: float
    sprung_mass_kg: float
    pitch_inertia_kg_m2: float
    roll_inertia_kg_m2: float
    corners: tuple[CornerParameters, ...]
    front_anti_roll_bar_n_m_rad: float = 0.0
    rear_anti_roll_bar_n_m_rad: float = 0.0
    seat_from_front_axle_m: float = 0.0
    seat_left_of_centre_m: float = 0.0
    gravity_m_s2: float = 9.81

    def corner(self, name: str) -> CornerParameters:
        """The corner ``name`` (one of :data:`CORNERS`)."""
        return self.corners[CORNERS.index(name)]

    def corner_position_m(self, name: str) -> tuple[float, float]:
        """(x, y) of a corner's wheel centre from the centre of gravity: x forward, y to the left [m]."""
        front = name.startswith("front")
        x = self.cg_from_front_axle_m if front else self.cg_from_front_axle_m - self.wheelbase_m
        half_track = (self.front_track_m if front else self.rear_track_m) / 2.0
        return x, half_track if name.endswith("left") else -half_track

    def seat_position_m(self) -> tuple[float, float]:
        """(x, y) of the seat from the centre of gravity: x forward, y to the left [m]."""
        return self.cg_from_front_axle_m - self.seat_from_front_axle_m, self.seat_left_of_centre_m

    def corner_sprung_mass_kg(self, name: str) -> float:
        """The share of the sprung mass a corner carries at rest, from the centre of gravity [kg].

        The axle loads follow from the moments about the other axle (front: ``m_s b / L``,
        rear: ``m_s a / L``, ``b = L - a``); with the centre of gravity on the centre plane, each
        axle's load splits equally left and right.
        """
        a, wheelbase = self.cg_from_front_axle_m, self.wheelbase_m
        arm = wheelbase - a if name.startswith("front") else a
        return self.sprung_mass_kg * arm / wheelbase / 2.0

    def anti_roll_bar_n_m_rad(self, name: str) -> float:
        """The roll stiffness of the anti-roll bar of the axle of corner ``name`` [N m/rad]."""
        return self.front_anti_roll_bar_n_m_rad if name.startswith("front") else self.rear_anti_roll_bar_n_m_rad

    def track_m(self, name: str) -> float:
        """The track of the axle of corner ``name`` [m]."""
        return self.front_track_m if name.startswith("front") else self.rear_track_m

    @property
    def total_mass_kg(self) -> float:
        """Sprung mass plus the four unsprung masses [kg]."""
        return self.sprung_mass_kg + sum(c.unsprung_mass_kg for c in self.corners)

    @classmethod
    def from_mapping(cls, data: Any, source: str | Path = "<mapping>") -> "FullVehicleParameters":
        """Validate and build from the ``full_vehicle:`` block of a YAML file.

        Raises
        ------
        ConfigError
            One line naming the file and the field: a missing, unknown or non-finite field, a
            non-positive length, mass, inertia, stiffness or damping, a centre of gravity
            outside the wheelbase, travel bounds not around 0, a missing or unknown corner, or
            corner sprung masses that do not sum to ``sprung_mass_kg`` or disagree with the
            centre of gravity (:data:`SPRUNG_MASS_TOLERANCE`).
        """
        fields = MappingFields(data, source, _TOP_KEY)
        name = fields.string("name", "full_vehicle")
        values = {key: fields.number(key, positive=True) for key in (
            "wheelbase_m", "front_track_m", "rear_track_m", "cg_height_m", "sprung_mass_kg",
            "pitch_inertia_kg_m2", "roll_inertia_kg_m2")}
        values["cg_from_front_axle_m"] = fields.number("cg_from_front_axle_m")
        for key in ("front_anti_roll_bar_n_m_rad", "rear_anti_roll_bar_n_m_rad"):
            values[key] = fields.number(key, 0.0, minimum=0.0)
        values["seat_from_front_axle_m"] = fields.number("seat_from_front_axle_m", 0.0)
        values["seat_left_of_centre_m"] = fields.number("seat_left_of_centre_m", 0.0)
        values["gravity_m_s2"] = fields.number("gravity_m_s2", 9.81, positive=True)
        fields.used.add("corners")  # read below, by _read_corners
        fields.finish()
        wheelbase, a = values["wheelbase_m"], values["cg_from_front_axle_m"]
        if not 0.0 < a < wheelbase:
            raise ConfigError(source, f"{_TOP_KEY}.cg_from_front_axle_m",
                              f"{a} m lies outside the wheelbase (must be between 0 and wheelbase_m = {wheelbase} m)")
        params = cls(name=name, corners=_read_corners(data.get("corners"), source), **values)
        _check_sprung_masses(params, source)
        return params


def _read_corners(data: Any, source: str | Path) -> tuple[CornerParameters, ...]:
    """The four corners of the ``corners:`` block, in the order of :data:`CORNERS`."""
    prefix = f"{_TOP_KEY}.corners"
    if not isinstance(data, Mapping):
        raise ConfigError(source, prefix, f"expected a mapping of the corners {', '.join(CORNERS)}, "
                                          f"got {type(data).__name__}")
    refuse_unknown_fields(data, CORNERS, source, prefix)
    corners = []
    for name in CORNERS:
        if name not in data:
            raise ConfigError(source, f"{prefix}.{name}", "missing corner")
        fields = MappingFields(data[name], source, f"{prefix}.{name}")
        # Every value of a corner is given: a default would hide a corner left half-written.
        values = {key: fields.number(key, positive=True) for key in (
            "sprung_mass_kg", "unsprung_mass_kg", "spring_stiffness_n_m", "damping_n_s_m", "tire_stiffness_n_m")}
        values["deflection_min_m"] = fields.number("deflection_min_m")
        values["deflection_max_m"] = fields.number("deflection_max_m")
        fields.finish()
        if not values["deflection_min_m"] < 0.0 < values["deflection_max_m"]:
            raise ConfigError(source, f"{prefix}.{name}.deflection_min_m",
                              "travel bounds must satisfy deflection_min_m < 0 < deflection_max_m, got "
                              f"[{values['deflection_min_m']}, {values['deflection_max_m']}]")
        corners.append(CornerParameters(name=name, **values))
    return tuple(corners)


def _check_sprung_masses(params: FullVehicleParameters, source: str | Path) -> None:
    """Refuse corner sprung masses that do not sum to the sprung mass or disagree with the CG."""
    tolerance = SPRUNG_MASS_TOLERANCE * params.sprung_mass_kg
    total = sum(c.sprung_mass_kg for c in params.corners)
    if abs(total - params.sprung_mass_kg) > tolerance:
        raise ConfigError(source, f"{_TOP_KEY}.sprung_mass_kg",
                          f"is {params.sprung_mass_kg:g} kg, but the corners' sprung masses sum to {total:g} kg "
                          f"(tolerance {tolerance:.3g} kg)")
    for corner in params.corners:
        implied = params.corner_sprung_mass_kg(corner.name)
        if abs(corner.sprung_mass_kg - implied) > tolerance:
            axle = "b" if corner.name.startswith("front") else "a"
            raise ConfigError(source, f"{_TOP_KEY}.corners.{corner.name}.sprung_mass_kg",
                              f"is {corner.sprung_mass_kg:g} kg, but the centre of gravity implies {implied:.4g} kg "
                              f"(m_s {axle} / (2 L), tolerance {tolerance:.3g} kg)")


def load_full_vehicle(path: str | Path) -> FullVehicleParameters:
    """Load :class:`FullVehicleParameters` from the ``full_vehicle:`` block of a YAML file.

    Parameters
    ----------
    path : str or Path
        For example ``config/vehicle/renault_scenic_full.yaml``.

    Raises
    ------
    ConfigError
        The file cannot be read, or a field is invalid (one line naming the file and field).
    """
    return FullVehicleParameters.from_mapping(load_yaml_block(path, _TOP_KEY, alone=True), source=path)


def static_corner_loads_n(vehicle: FullVehicleParameters) -> dict[str, float]:
    """The tire loads at rest [N]: each corner's share of the sprung weight plus its unsprung weight.

    Parameters
    ----------
    vehicle : FullVehicleParameters
        The car.

    Returns
    -------
    dict
        Corner name -> load [N], in the order of :data:`CORNERS`; they sum to the total weight.
    """
    g = vehicle.gravity_m_s2
    return {c.name: (vehicle.corner_sprung_mass_kg(c.name) + c.unsprung_mass_kg) * g for c in vehicle.corners}


def corner_vehicle(vehicle: FullVehicleParameters, name: str) -> VehicleParameters:
    """A corner as a quarter car: its static share of the sprung mass on its own suspension.

    The sprung mass is the share the centre of gravity implies
    (:meth:`FullVehicleParameters.corner_sprung_mass_kg`, which the file's value agrees with);
    the rest is the corner's own. The quarter car is exact for the corner when all four
    corners move alike (heave of a car symmetric front to rear); pitch, roll and the bars
    couple the corners otherwise (:mod:`suspension_core.seven_dof`).

    Parameters
    ----------
    vehicle : FullVehicleParameters
        The car.
    name : str
        One of :data:`CORNERS`.

    Returns
    -------
    VehicleParameters
        Named ``<car>_<corner>``.
    """
    c = vehicle.corner(name)
    return VehicleParameters(name=f"{vehicle.name}_{name}", sprung_mass_kg=vehicle.corner_sprung_mass_kg(name),
                             unsprung_mass_kg=c.unsprung_mass_kg, spring_stiffness_n_m=c.spring_stiffness_n_m,
                             damping_n_s_m=c.damping_n_s_m, tire_stiffness_n_m=c.tire_stiffness_n_m,
                             deflection_min_m=c.deflection_min_m, deflection_max_m=c.deflection_max_m,
                             gravity_m_s2=vehicle.gravity_m_s2)


def corner_vehicles(vehicle: FullVehicleParameters) -> dict[str, VehicleParameters]:
    """:func:`corner_vehicle` of every corner, in the order of :data:`CORNERS`."""
    return {name: corner_vehicle(vehicle, name) for name in CORNERS}
