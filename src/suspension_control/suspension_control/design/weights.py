"""H-infinity weights and the generalized plant P(rho) (docs/method.md Sections 3 and 8).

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
from typing import Any

import numpy as np

from suspension_core.errors import ConfigError
from suspension_core.fields import MappingFields
from suspension_core.linear_models import CONTROLLER_INPUTS, ActuatorLag, actuated_car, measured_rows
from suspension_core.state_space import StateSpace
from suspension_core.vehicle import VehicleParameters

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

    @classmethod
    def from_mapping(cls, data: Any, source: str = "<mapping>", prefix: str = "weights.units") -> "UnitConvention":
        """Validate and build from the ``units:`` block of the weights (absent fields: the defaults)."""
        fields = MappingFields(data, source, prefix)
        default = cls()
        units = cls(length_unit=fields.choice("length_unit", tuple(LENGTH_UNITS_M), default.length_unit),
                    force_unit=fields.choice("force_unit", tuple(FORCE_UNITS_N), default.force_unit))
        fields.finish()
        return units


@dataclass(frozen=True)
class WeightParameters:
    """Every weight parameter of docs/method.md Section 3, in the units of ``units``.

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
    #: Load disturbance on the chassis, ``F_load = load_gain / (s / (2 pi load_cutoff_hz) + 1) w_load``
    #: in force units (0 = none, the method's plant). An option of the static-load study
    #: (docs/design.md); the shipped designs hold the load by the sensor structure instead.
    load_gain: float = 0.0
    load_cutoff_hz: float = 0.5

    def to_dict(self) -> dict[str, Any]:
        """Plain-dict form (YAML files, design hashes); the load weight only when used."""
        data = asdict(self)
        if self.load_gain == 0.0:
            del data["load_gain"], data["load_cutoff_hz"]
        return data

    @classmethod
    def from_mapping(cls, data: Any, source: str = "<mapping>", prefix: str = "weights") -> "WeightParameters":
        """Validate and build from the ``weights:`` block of a design file (absent fields: the defaults).

        Raises
        ------
        ConfigError
            Naming the source and the field for unknown fields, non-numbers, a
            non-positive cutoff (an unstable or integrating weight) or gain, or an
            unknown unit.
        """
        fields = MappingFields(data, source, prefix)
        numbers = {name: fields.number(name, spec.default) for name, spec in cls.__dataclass_fields__.items()
                   if name != "units"}
        fields.used.add("units")
        units = fields.data.get("units")
        weights = cls(units=UnitConvention.from_mapping({} if units is None else units, source, f"{prefix}.units"),
                      **numbers)
        fields.finish()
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
        if self.load_gain < 0.0 or (self.load_gain > 0.0 and not self.load_cutoff_hz > 0.0):
            return ("load_gain" if self.load_gain < 0.0 else "load_cutoff_hz"), \
                "must be >= 0 (load_gain) and > 0 (load_cutoff_hz): a stable low-pass load weight"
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
                       load_gain=self.load_gain * fu, units=UnitConvention("m", "N"))


@dataclass(frozen=True)
class SensorModel:
    """What the controller measures, and the fixed filters in front of the synthesized part.

    The controller applied is ``K_impl = K F``: the synthesized ``K`` from the filtered
    measurements y, behind a fixed sensor filter ``F`` from the physical signals
    (:data:`suspension_core.linear_models.CONTROLLER_INPUTS`) to y. F is part of the generalized plant, so the synthesis
    knows it, and part of the controller file, so the runtime sees only z_def and z_s''.

    Attributes
    ----------
    deflection_washout_hz : float
        Corner of a first-order high pass ``s / (s + 2 pi f)`` on the measured deflection
        (0 = none). With it the controller's output has no DC part from z_def, so the
        static stiffness is the spring's, whatever the synthesis returns.
    chassis_acceleration : bool
        Also measure z_s'' (docs/method.md Section 3 measures z_def only).
    acceleration_cutoff_hz : float
        Corner of the leaky integrator ``1 / (s + 2 pi f)`` that turns z_s'' into an
        absolute-velocity signal (z_s' above f); keeps D22 = 0.
    acceleration_noise_gain : float
        Noise on that signal, in the weights' length unit per second (like W_n).
    """

    deflection_washout_hz: float = 0.0
    chassis_acceleration: bool = False
    acceleration_cutoff_hz: float = 0.2
    acceleration_noise_gain: float = 1e-3

    @property
    def inputs(self) -> tuple[str, ...]:
        """The physical signals the implemented controller reads, in order."""
        names = tuple(CONTROLLER_INPUTS)  # ("deflection_m", "sprung_accel_m_s2")
        return names[:2] if self.chassis_acceleration else names[:1]

    @property
    def n_filter_states(self) -> int:
        return int(self.deflection_washout_hz > 0.0) + int(self.chassis_acceleration)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_mapping(cls, data: Any, source: str = "<mapping>", prefix: str = "measurement") -> "SensorModel":
        """Validate and build from the ``measurement:`` block of a design file (absent fields: the defaults).

        Raises
        ------
        ConfigError
            Naming the source and the field.
        """
        fields = MappingFields(data, source, prefix)
        default = cls()
        fields.used.add("chassis_acceleration")
        chassis_acceleration = fields.data.get("chassis_acceleration")
        if chassis_acceleration is None:
            chassis_acceleration = default.chassis_acceleration
        elif not isinstance(chassis_acceleration, bool):
            raise ConfigError(source, f"{prefix}.chassis_acceleration",
                              f"expected true or false, got {chassis_acceleration!r}")
        sensors = cls(
            deflection_washout_hz=fields.number("deflection_washout_hz", default.deflection_washout_hz, minimum=0.0),
            chassis_acceleration=chassis_acceleration,
            acceleration_cutoff_hz=fields.number("acceleration_cutoff_hz", default.acceleration_cutoff_hz,
                                                 positive=True),
            acceleration_noise_gain=fields.number("acceleration_noise_gain", default.acceleration_noise_gain,
                                                  positive=True))
        fields.finish()
        return sensors


@dataclass(frozen=True)
class GeneralizedPlant:
    """``P = [A, B1, B2; C1, D11, D12; C2, D21, D22]`` with w = [w1, w2, ...], z = [z1, z2, z3].

    State ``[z_s, z_s', z_us, z_us', <actuator>, x_Wzs, x_Wzdef, <sensor filters>, <load weight>]`` (SI);
    w = [road, deflection noise, (acceleration noise), (load)]; u = u_hinf in N;
    y = the filtered measurements (see :class:`SensorModel`).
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


def sensor_filter(sensors: SensorModel) -> StateSpace:
    """The fixed filter F from the physical signals (``sensors.inputs``) to the synthesis's y.

    States: the washout's (``x_w' = w_w (z_def - x_w)``, ``y1 = z_def - x_w``), then the
    leaky integrator's (``x_a' = -w_a x_a + z_s''``, ``y2 = x_a``), as in the generalized plant.
    """
    n_in = len(sensors.inputs)
    n = sensors.n_filter_states
    A, B = np.zeros((n, n)), np.zeros((n, n_in))
    C, D = np.zeros((n_in, n)), np.zeros((n_in, n_in))
    D[0, 0] = 1.0
    k = 0
    if sensors.deflection_washout_hz > 0.0:
        w = 2.0 * math.pi * sensors.deflection_washout_hz
        A[k, k], B[k, 0], C[0, k] = -w, w, -1.0
        k += 1
    if sensors.chassis_acceleration:
        A[k, k], B[k, 1], C[1, k] = -2.0 * math.pi * sensors.acceleration_cutoff_hz, 1.0, 1.0
    return StateSpace(A, B, C, D)


def implemented_controller(controller: StateSpace, sensors: SensorModel) -> StateSpace:
    """``K F``: the synthesized controller behind the sensor filter, from ``sensors.inputs`` to u_hinf.

    State ``[x_K, x_F]``. With the leaky integrator the z_s'' column of D is 0.
    """
    f = sensor_filter(sensors)
    if f.n_states == 0:
        return controller
    nk, nf = controller.n_states, f.n_states
    A = np.block([[controller.A, controller.B @ f.C], [np.zeros((nf, nk)), f.A]])
    B = np.vstack([controller.B @ f.D, f.B])
    C = np.hstack([controller.C, controller.D @ f.C])
    return StateSpace(A, B, C, controller.D @ f.D)


def generalized_plant(vehicle: VehicleParameters, weights: WeightParameters, rho1: float, rho2: float,
                      c0_n_s_per_m: float | None = None, sensors: SensorModel | None = None,
                      actuator: ActuatorLag | None = None) -> GeneralizedPlant:
    """Build P(rho) of docs/method.md Section 3 in SI.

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
    sensors : SensorModel, optional
        What is measured (default: z_def alone, unfiltered: the method's plant).
    actuator : ActuatorLag, optional
        The actuator's lag between the controller's output and the car's force
        (:func:`suspension_core.linear_models.actuated_car`: it carries the whole request
        ``u_hinf - c0 z_def'``); its states follow the car's. Default: ideal, the method's plant.

    Returns
    -------
    GeneralizedPlant
        Only C1 depends on (rho1, rho2); B2, C2, D12, D21 are constant.
    """
    sensors = SensorModel() if sensors is None else sensors
    w = weights.in_si()
    car = actuated_car(vehicle, c0_n_s_per_m, actuator)
    nc = car.n_states  # 4, and the actuator's states
    w_zs, w_zdef = 2.0 * math.pi * w.zs_cutoff_hz, 2.0 * math.pi * w.zdef_cutoff_hz
    with_load = w.load_gain > 0.0
    n = nc + 2 + sensors.n_filter_states + int(with_load)
    n_w = 2 + int(sensors.chassis_acceleration) + int(with_load)
    n_y = len(sensors.inputs)
    A = np.zeros((n, n))
    A[:nc, :nc] = car.A
    # First-order weight filters x_w' = -w x_w + w signal, output gain * rho * x_w.
    A[nc, nc], A[nc, :nc] = -w_zs, w_zs * car.C[0]
    A[nc + 1, nc + 1], A[nc + 1, :nc] = -w_zdef, w_zdef * car.C[1]
    B1 = np.zeros((n, n_w))
    B1[:nc, 0] = car.B[:, 0] * w.road_gain
    B2 = np.zeros((n, 1))
    B2[:nc, 0] = car.B[:, 1]
    D21 = np.zeros((n_y, n_w))
    D21[0, 1] = w.noise_gain
    # The sensor filter F (sensor_filter: the controller file holds K F), driven by the car's
    # measured signals s = Cs x_car + Ds u: x_F' = A_F x_F + B_F s, y = C_F x_F + D_F s.
    f = sensor_filter(sensors)
    rows = measured_rows(sensors.inputs)
    cs, ds = car.C[rows], car.D[rows, 1:]
    nf = f.n_states
    filt = slice(nc + 2, nc + 2 + nf)
    A[filt, :nc], A[filt, filt], B2[filt] = f.B @ cs, f.A, f.B @ ds
    C2 = np.hstack([f.D @ cs, np.zeros((n_y, 2)), f.C, np.zeros((n_y, n - nc - 2 - nf))])
    if np.any(f.D @ ds != 0.0):
        raise ValueError("the sensor filter passes u straight to y (D22 != 0)")
    if sensors.chassis_acceleration:
        D21[1, 2] = sensors.acceleration_noise_gain * weights.units.length_unit_m
    if with_load:
        # A force on the chassis only (the payload's weight): through z_s'' into the car and the
        # sensor filter, like u but without the reaction on the wheel.
        k = nc + 2 + nf
        wl = 2.0 * math.pi * w.load_cutoff_hz
        A[k, k], B1[k, n_w - 1] = -wl, wl
        A[1, k] = w.load_gain / vehicle.sprung_mass_kg
        # Its part of the measured signals: it adds load_gain x_l / m_s to z_s'' directly.
        in_signals = np.array([w.load_gain / vehicle.sprung_mass_kg if car_row == 2 else 0.0 for car_row in rows])
        A[filt, k] = f.B @ in_signals
    C1 = np.zeros((3, n))
    C1[0, nc] = w.zs_gain * rho1
    C1[1, nc + 1] = w.zdef_gain * rho2
    D12 = np.array([[0.0], [0.0], [w.u_gain]])
    return GeneralizedPlant(A=A, B1=B1, B2=B2, C1=C1, D11=np.zeros((3, n_w)), D12=D12, C2=C2, D21=D21,
                            D22=np.zeros((n_y, 1)), length_unit_m=weights.units.length_unit_m)
