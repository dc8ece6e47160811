"""H-infinity weights and the generalized plant P(rho) (method.md Sections 3 and 8).

The published weights carry no units. :class:`UnitConvention` states the units the
weight *values* are written in (a length unit for z_s, z_def, z_r, n and a force unit
for u); :func:`generalized_plant` converts them to SI, so the plant, the controller and
everything downstream stay in SI (controller input z_def in m, output u_hinf in N):

    W_z (SI, per m)   = W_z (per length unit) / length_unit_m
    W_u (SI, per N)   = W_u (per force unit)  / force_unit_n
    W_zr, W_n (SI, m) = W_zr, W_n (length units) * length_unit_m

Plain numpy, no ROS.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace
from typing import Any, Mapping

import numpy as np

from quarter_car_sim.vehicle import ConfigError, VehicleParameters

from .models import StateSpace, quarter_car

#: Units a weight value may be written in, with their size in SI.
LENGTH_UNITS_M: dict[str, float] = {"m": 1.0, "cm": 1e-2, "mm": 1e-3}
FORCE_UNITS_N: dict[str, float] = {"N": 1.0, "daN": 10.0, "kN": 1e3}


@dataclass(frozen=True)
class UnitConvention:
    """Units the weight values are written in.

    Attributes
    ----------
    length_unit : str
        Unit of z_s, z_def (weight inputs) and z_r, n (weight outputs): m, cm or mm.
    force_unit : str
        Unit of u (input of W_u): N, daN or kN.
    """

    length_unit: str = "cm"
    force_unit: str = "N"

    @property
    def length_unit_m(self) -> float:
        return LENGTH_UNITS_M[self.length_unit]

    @property
    def force_unit_n(self) -> float:
        return FORCE_UNITS_N[self.force_unit]


@dataclass(frozen=True)
class WeightParameters:
    """Every weight parameter of method.md Section 3, in the units of ``units``.

    ``W_zs(rho1) = zs_gain rho1 / (s / (2 pi zs_cutoff_hz) + 1)``,
    ``W_zdef(rho2) = zdef_gain rho2 / (s / (2 pi zdef_cutoff_hz) + 1)``,
    ``W_u = u_gain``, ``z_r = road_gain w1``, ``n = noise_gain w2``.
    """

    zs_gain: float = 10.0
    zs_cutoff_hz: float = 6.0
    zdef_gain: float = 20.0
    zdef_cutoff_hz: float = 1.0
    u_gain: float = 5e-2
    road_gain: float = 7e-3
    noise_gain: float = 1e-4
    units: UnitConvention = field(default_factory=UnitConvention)

    def to_dict(self) -> dict[str, Any]:
        """Plain-dict form (YAML files, design hashes)."""
        return asdict(self)

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], source: str = "<mapping>", prefix: str = "weights") -> "WeightParameters":
        """Validate and build from the ``weights:`` block of a design file.

        Raises
        ------
        ConfigError
            Naming the source and the field for unknown fields, non-numbers, a
            non-positive cutoff (an unstable or integrating weight) or gain, or an
            unknown unit.
        """
        if not isinstance(data, Mapping):
            raise ConfigError(source, prefix, f"expected a mapping, got {type(data).__name__}")
        known = set(cls.__dataclass_fields__)
        unknown = sorted(set(data) - known)
        if unknown:
            raise ConfigError(source, f"{prefix}.{unknown[0]}", f"unknown field (known: {', '.join(sorted(known))})")
        values: dict[str, Any] = {}
        for name in known - {"units"}:
            if name not in data:
                continue
            value = data[name]
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ConfigError(source, f"{prefix}.{name}", f"expected a finite number, got {value!r}")
            values[name] = float(value)
        units_data = data.get("units", {})
        if not isinstance(units_data, Mapping):
            raise ConfigError(source, f"{prefix}.units", "expected a mapping {length_unit, force_unit}")
        unknown = sorted(set(units_data) - {"length_unit", "force_unit"})
        if unknown:
            raise ConfigError(source, f"{prefix}.units.{unknown[0]}", "unknown field (known: force_unit, length_unit)")
        units = UnitConvention(**{k: str(v) for k, v in units_data.items()})
        if units.length_unit not in LENGTH_UNITS_M:
            raise ConfigError(source, f"{prefix}.units.length_unit",
                              f"unknown unit {units.length_unit!r} (known: {', '.join(LENGTH_UNITS_M)})")
        if units.force_unit not in FORCE_UNITS_N:
            raise ConfigError(source, f"{prefix}.units.force_unit",
                              f"unknown unit {units.force_unit!r} (known: {', '.join(FORCE_UNITS_N)})")
        weights = cls(units=units, **values)
        problem = weights.problem()
        if problem is not None:
            name, text = problem
            raise ConfigError(source, f"{prefix}.{name}", text)
        return weights

    def problem(self) -> tuple[str, str] | None:
        """The first ill-posed parameter as ``(field, explanation)``, or None when valid."""
        for name in ("zs_cutoff_hz", "zdef_cutoff_hz"):
            value = getattr(self, name)
            if not value > 0.0:
                return name, (f"must be > 0 (got {value}): a weight pole at s = -2 pi f >= 0 is unstable or "
                              "integrating, the generalized plant would not be stabilizable")
        for name in ("zs_gain", "zdef_gain"):
            if not getattr(self, name) > 0.0:
                return name, f"must be > 0 (got {getattr(self, name)})"
        if not self.u_gain > 0.0:
            return "u_gain", (f"must be > 0 (got {self.u_gain}): with W_u = 0 the matrix D12 is rank deficient "
                              "(the control effort is not penalized, the problem is singular)")
        if not self.noise_gain > 0.0:
            return "noise_gain", (f"must be > 0 (got {self.noise_gain}): with W_n = 0 the matrix D21 is rank "
                                  "deficient (noise-free measurement, the problem is singular)")
        if not self.road_gain > 0.0:
            return "road_gain", f"must be > 0 (got {self.road_gain})"
        return None

    def in_si(self) -> "WeightParameters":
        """The same weights with gains converted to SI (metres and newtons)."""
        lu, fu = self.units.length_unit_m, self.units.force_unit_n
        return replace(self, zs_gain=self.zs_gain / lu, zdef_gain=self.zdef_gain / lu, u_gain=self.u_gain / fu,
                       road_gain=self.road_gain * lu, noise_gain=self.noise_gain * lu,
                       units=UnitConvention("m", "N"))


@dataclass(frozen=True)
class GeneralizedPlant:
    """``P = [A, B1, B2; C1, D11, D12; C2, D21, D22]`` with w = [w1, w2], z = [z1, z2, z3].

    State ``[z_s, z_s', z_us, z_us', x_Wzs, x_Wzdef]`` (SI); u = u_hinf in N, y = z_def + n in m.
    """

    A: np.ndarray
    B1: np.ndarray
    B2: np.ndarray
    C1: np.ndarray
    D11: np.ndarray
    D12: np.ndarray
    C2: np.ndarray
    D21: np.ndarray
    D22: np.ndarray
    #: Unit [m] the weights' lengths are written in: the synthesis tries this numerical
    #: state scaling first (see ``lmi.NUMERICAL_SCALINGS``).
    length_unit_m: float = 1.0

    @property
    def sizes(self) -> tuple[int, int, int, int, int]:
        """``(n_states, n_w, n_u, n_z, n_y)``."""
        return self.A.shape[0], self.B1.shape[1], self.B2.shape[1], self.C1.shape[0], self.C2.shape[0]

    def as_state_space(self) -> StateSpace:
        """The whole plant as one StateSpace with inputs [w, u] and outputs [z, y]."""
        return StateSpace(self.A, np.hstack([self.B1, self.B2]), np.vstack([self.C1, self.C2]),
                          np.block([[self.D11, self.D12], [self.D21, self.D22]]))


def generalized_plant(vehicle: VehicleParameters, weights: WeightParameters, rho1: float, rho2: float,
                      c0_n_s_per_m: float | None = None) -> GeneralizedPlant:
    """Build P(rho) of method.md Section 3 in SI.

    Parameters
    ----------
    vehicle : VehicleParameters
        The car.
    weights : WeightParameters
        Weights in their unit convention (converted to SI here).
    rho1, rho2 : float
        Comfort and deflection weighting factors.
    c0_n_s_per_m : float, optional
        Damping of the synthesis model (default the passive damping c).

    Returns
    -------
    GeneralizedPlant
        Only C1 depends on (rho1, rho2); B2, C2, D12, D21 are constant.
    """
    w = weights.in_si()
    car = quarter_car(vehicle, c0_n_s_per_m)
    w_zs, w_zdef = 2.0 * math.pi * w.zs_cutoff_hz, 2.0 * math.pi * w.zdef_cutoff_hz
    n = 6
    A = np.zeros((n, n))
    A[:4, :4] = car.A
    # First-order weight filters x_w' = -w x_w + w signal, output gain * rho * x_w.
    A[4, 4], A[4, :4] = -w_zs, w_zs * car.C[0]
    A[5, 5], A[5, :4] = -w_zdef, w_zdef * car.C[1]
    B1 = np.zeros((n, 2))
    B1[:4, 0] = car.B[:, 0] * w.road_gain
    B2 = np.zeros((n, 1))
    B2[:4, 0] = car.B[:, 1]
    C1 = np.zeros((3, n))
    C1[0, 4] = w.zs_gain * rho1
    C1[1, 5] = w.zdef_gain * rho2
    D12 = np.array([[0.0], [0.0], [w.u_gain]])
    C2 = np.zeros((1, n))
    C2[0, :4] = car.C[1]
    D21 = np.array([[0.0, w.noise_gain]])
    return GeneralizedPlant(A=A, B1=B1, B2=B2, C1=C1, D11=np.zeros((3, 2)), D12=D12, C2=C2, D21=D21,
                            D22=np.zeros((1, 1)), length_unit_m=weights.units.length_unit_m)
