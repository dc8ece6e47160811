"""Quarter-car vehicle parameters, loaded from a vehicle YAML file in ``config/vehicle/``.

One definition of the car, shared by the plant backends (``quarter_car_sim``), the
controller design and the controller runtime (``suspension_control``). Plain Python, no ROS.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Mapping

from suspension_core.errors import ConfigError
from suspension_core.fields import MappingFields, finite_number, refuse_unknown_fields
from suspension_core.yaml_io import load_yaml_block


@dataclass(frozen=True)
class VehicleParameters:
    """Linearized quarter-car parameters, SI units.

    Attributes
    ----------
    sprung_mass_kg, unsprung_mass_kg : float
        m_s and m_us.
    spring_stiffness_n_m, damping_n_s_m : float
        k and c of the suspension, referred to the wheel.
    tire_stiffness_n_m : float
        k_t, radial tire stiffness.
    deflection_min_m, deflection_max_m : float
        Travel bounds of z_def from static equilibrium (min < 0 < max).
    gravity_m_s2 : float
        Gravitational acceleration.
    """

    name: str = "renault_scenic"
    sprung_mass_kg: float = 315.0
    unsprung_mass_kg: float = 37.5
    spring_stiffness_n_m: float = 29500.0
    damping_n_s_m: float = 1500.0
    tire_stiffness_n_m: float = 208000.0
    deflection_min_m: float = -0.09
    deflection_max_m: float = 0.05
    gravity_m_s2: float = 9.81

    def to_dict(self) -> dict[str, Any]:
        """Plain-dict form (for YAML files and design hashes)."""
        return asdict(self)

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], source: str | Path = "<mapping>") -> "VehicleParameters":
        """Validate and build from a mapping (the ``vehicle:`` block of a YAML file)."""
        if not isinstance(data, Mapping):
            raise ConfigError(source, "vehicle", f"expected a mapping, got {type(data).__name__}")
        known = set(cls.__dataclass_fields__)
        refuse_unknown_fields(data, known, source, "vehicle")
        values: dict[str, Any] = {}
        for name in known:
            if name not in data:
                continue
            value = data[name]
            if name == "name":
                values[name] = str(value)
                continue
            values[name] = finite_number(value, source, f"vehicle.{name}")
        params = cls(**values)
        for name in ("sprung_mass_kg", "unsprung_mass_kg", "spring_stiffness_n_m", "damping_n_s_m",
                     "tire_stiffness_n_m", "gravity_m_s2"):
            if getattr(params, name) <= 0.0:
                raise ConfigError(source, f"vehicle.{name}", f"must be > 0, got {getattr(params, name)}")
        if not params.deflection_min_m < 0.0 < params.deflection_max_m:
            raise ConfigError(source, "vehicle.deflection_min_m",
                              "travel bounds must satisfy deflection_min_m < 0 < deflection_max_m, got "
                              f"[{params.deflection_min_m}, {params.deflection_max_m}]")
        return params


#: The fields of a corner vehicle file's ``vehicle:`` block (:func:`load_vehicle`).
CORNER_FIELDS: tuple[str, ...] = ("corner_of", "corner")


def load_vehicle(path: str | Path) -> VehicleParameters:
    """Load :class:`VehicleParameters` from the ``vehicle:`` block of a YAML file.

    The block either states the quarter car's values, or names a corner of a full vehicle,
    ``vehicle: {corner_of: renault_scenic_full.yaml, corner: front_left}``: the quarter car
    is then that corner of the full-vehicle file
    (:func:`suspension_core.full_vehicle.corner_vehicle`), so a corner's controller and its
    design read the car from the one full-vehicle file. ``corner_of`` is found by the one
    path policy (:func:`suspension_core.paths.resolve_path`), this file's folder first.

    Parameters
    ----------
    path : str or Path
        For example ``config/vehicle/renault_scenic.yaml`` or
        ``config/vehicle/renault_scenic_full_front.yaml``.

    Raises
    ------
    ConfigError
        One line naming the file and the field: an invalid value; for a corner, an unknown
        corner, other fields beside ``corner_of`` and ``corner``, a full-vehicle file that is
        missing or invalid (its own file and field named after this file's ``corner_of``).
    """
    block = load_yaml_block(path, "vehicle")
    if isinstance(block, Mapping) and "corner_of" in block:
        return _load_corner(block, path)
    return VehicleParameters.from_mapping(block, source=path)


def _load_corner(block: Mapping[str, Any], path: str | Path) -> VehicleParameters:
    """The quarter car of a corner vehicle file's ``vehicle: {corner_of, corner}`` block."""
    # Imported here: suspension_core.full_vehicle builds on this module's VehicleParameters.
    from suspension_core.full_vehicle import CORNERS, corner_vehicle, load_full_vehicle
    from suspension_core.paths import resolve_path

    for key in block:
        if key not in CORNER_FIELDS:
            raise ConfigError(path, f"vehicle.{key}",
                              "a corner of a full vehicle takes its values from the full-vehicle file "
                              f"(corner_of): give only {' and '.join(CORNER_FIELDS)}")
    fields = MappingFields(block, path, "vehicle")
    corner = fields.choice("corner", CORNERS)
    full_path = resolve_path(fields.string("corner_of"), [Path(path).parent], source=path, field="vehicle.corner_of")
    try:
        full = load_full_vehicle(full_path)
    except ConfigError as exc:
        raise ConfigError(f"{path} (vehicle.corner_of: {exc.source})", exc.field, exc.problem) from None
    return corner_vehicle(full, corner)
