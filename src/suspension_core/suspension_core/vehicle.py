"""Quarter-car vehicle parameters, loaded from a vehicle YAML file in ``config/vehicle/``.

One definition of the car, shared by the plant backends (``quarter_car_sim``), the
controller design and the controller runtime (``suspension_control``). Plain Python, no ROS.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Mapping

from suspension_core.errors import ConfigError
from suspension_core.fields import finite_number, refuse_unknown_fields
from suspension_core.yaml_io import load_yaml_file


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


def load_vehicle(path: str | Path) -> VehicleParameters:
    """Load :class:`VehicleParameters` from the ``vehicle:`` block of a YAML file."""
    data = load_yaml_file(path)
    if not isinstance(data, Mapping) or "vehicle" not in data:
        raise ConfigError(path, "vehicle", "missing top-level 'vehicle:' block")
    return VehicleParameters.from_mapping(data["vehicle"], source=path)
