"""Nonlinear suspension characteristics: a progressive spring and an asymmetric damper.

Both curves are tables referred to the wheel (forces and displacements at the wheel
centre, vertical), relative to static equilibrium, loaded from a YAML file
(``config/vehicle/suspension_tables.yaml``) with :func:`load_suspension_tables`.

Sign convention (the one of the 2-DOF model, ``z_def = z_s - z_us``)::

    m_s  z_s''  = -F_k(z_def) - F_c(z_def') + u
    m_us z_us'' =  F_k(z_def) + F_c(z_def') - u - k_t (z_us - z_r)

so ``F_k`` is the spring force *in addition to the static preload* (``F_k(0) = 0``,
increasing with ``z_def``) and ``F_c`` is dissipative (``F_c(v) v >= 0``). Between
table points the curves are linear; beyond the ends they are extended linearly with the
slope of the end segment. Plain Python + numpy, no ROS.
"""
from __future__ import annotations

from bisect import bisect_right
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping, overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

from suspension_core.errors import ConfigError
from suspension_core.fields import finite_number, refuse_unknown_fields
from suspension_core.vehicle import VehicleParameters
from suspension_core.yaml_io import load_yaml_file

_TOP_KEY = "suspension_tables"


def _interp_extrap(x: ArrayLike, xp: NDArray[np.float64], fp: NDArray[np.float64]) -> Any:
    """Piecewise-linear interpolation with linear extrapolation past both ends."""
    x_arr = np.asarray(x, dtype=float)
    y = np.interp(x_arr, xp, fp)
    low_slope = (fp[1] - fp[0]) / (xp[1] - xp[0])
    high_slope = (fp[-1] - fp[-2]) / (xp[-1] - xp[-2])
    y = np.where(x_arr < xp[0], fp[0] + low_slope * (x_arr - xp[0]), y)
    y = np.where(x_arr > xp[-1], fp[-1] + high_slope * (x_arr - xp[-1]), y)
    if y.ndim == 0:
        return float(y)
    return y


def _slope_at_zero(xp: NDArray[np.float64], fp: NDArray[np.float64]) -> tuple[float, float]:
    """Left and right slopes of the piecewise-linear curve at x = 0."""
    i = int(np.searchsorted(xp, 0.0, side="right"))  # xp[i-1] <= 0 < xp[i]
    i = min(max(i, 1), len(xp) - 1)
    right = (fp[i] - fp[i - 1]) / (xp[i] - xp[i - 1])
    if xp[i - 1] == 0.0 and i - 1 >= 1:
        left = (fp[i - 1] - fp[i - 2]) / (xp[i - 1] - xp[i - 2])
    else:
        left = right
    return float(left), float(right)


@dataclass(frozen=True)
class SuspensionTables:
    """Spring and damper curves referred to the wheel, relative to static equilibrium.

    Attributes
    ----------
    spring_deflection_m, spring_force_table_n : numpy.ndarray
        Spring table: ``F_k`` [N] at deflections ``z_def`` [m] (sorted, increasing force,
        ``F_k(0) = 0``).
    damper_rate_m_s, damper_force_table_n : numpy.ndarray
        Damper table: ``F_c`` [N] at deflection rates [m/s] (sorted, ``F_c v >= 0``;
        positive rate = rebound).
    travel_min_m, travel_max_m : float
        Hard end stops (deflection from static, inside the spring table).
    name : str
        Label of the data set.
    source : str
        File the tables came from (for messages).
    """

    spring_deflection_m: NDArray[np.float64]
    spring_force_table_n: NDArray[np.float64]
    damper_rate_m_s: NDArray[np.float64]
    damper_force_table_n: NDArray[np.float64]
    travel_min_m: float
    travel_max_m: float
    name: str = "suspension_tables"
    source: str = "<mapping>"

    @overload
    def spring_force_n(self, deflection_m: float) -> float: ...
    @overload
    def spring_force_n(self, deflection_m: ArrayLike) -> NDArray[np.float64]: ...

    def spring_force_n(self, deflection_m: Any) -> Any:
        """Spring force ``F_k(z_def)`` beyond the static preload [N].

        Parameters
        ----------
        deflection_m : float or array_like
            Deflection ``z_def`` from static equilibrium [m].

        Returns
        -------
        float or numpy.ndarray
            Same shape as the input.
        """
        return _interp_extrap(deflection_m, self.spring_deflection_m, self.spring_force_table_n)

    @overload
    def damper_force_n(self, rate_m_s: float) -> float: ...
    @overload
    def damper_force_n(self, rate_m_s: ArrayLike) -> NDArray[np.float64]: ...

    def damper_force_n(self, rate_m_s: Any) -> Any:
        """Damper force ``F_c(z_def')`` [N] (rebound positive).

        Parameters
        ----------
        rate_m_s : float or array_like
            Deflection rate [m/s].

        Returns
        -------
        float or numpy.ndarray
            Same shape as the input.
        """
        return _interp_extrap(rate_m_s, self.damper_rate_m_s, self.damper_force_table_n)

    def spring_stiffness_at_zero_n_m(self) -> float:
        """Slope of the spring table at ``z_def = 0`` (right-hand slope) [N/m]."""
        return _slope_at_zero(self.spring_deflection_m, self.spring_force_table_n)[1]

    def damping_at_zero_n_s_m(self) -> float:
        """Slope of the damper table at zero rate (right-hand slope) [N s/m]."""
        return _slope_at_zero(self.damper_rate_m_s, self.damper_force_table_n)[1]

    def check_matches_vehicle(self, vehicle: VehicleParameters, rel_tol: float = 0.02) -> None:
        """Check that the slopes at zero equal the vehicle's k and c, and the travel bounds match.

        Raises
        ------
        ConfigError
            Naming the first field that disagrees.
        """
        checks = (
            ("spring.force_n", self.spring_stiffness_at_zero_n_m(), vehicle.spring_stiffness_n_m, "slope at 0"),
            ("damper.force_n", self.damping_at_zero_n_s_m(), vehicle.damping_n_s_m, "slope at 0"),
        )
        for field, have, want, what in checks:
            if abs(have - want) > rel_tol * abs(want):
                raise ConfigError(self.source, f"{_TOP_KEY}.{field}",
                                  f"{what} is {have:.6g}, the vehicle's linearized value is {want:.6g}")
        for field, have, want in (("travel_min_m", self.travel_min_m, vehicle.deflection_min_m),
                                  ("travel_max_m", self.travel_max_m, vehicle.deflection_max_m)):
            if abs(have - want) > 1e-9:
                raise ConfigError(self.source, f"{_TOP_KEY}.{field}",
                                  f"is {have}, the vehicle's travel bound is {want}")

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], source: str | Path = "<mapping>") -> "SuspensionTables":
        """Validate and build from the ``suspension_tables:`` block of a YAML file.

        Raises
        ------
        ConfigError
            Missing or malformed field, unsorted abscissae, a non-monotonic spring, a
            damper that adds energy, or a travel bound outside the spring table.
        """
        if not isinstance(data, Mapping):
            raise ConfigError(source, _TOP_KEY, f"expected a mapping, got {type(data).__name__}")
        known = {"name", "travel_min_m", "travel_max_m", "spring", "damper", "referred_to"}
        refuse_unknown_fields(data, known, source, _TOP_KEY)
        referred = data.get("referred_to", "wheel")
        if referred != "wheel":
            raise ConfigError(source, f"{_TOP_KEY}.referred_to", f"only 'wheel' is supported, got {referred!r}")

        x_k, f_k = _read_curve(data, "spring", "deflection_m", source)
        x_c, f_c = _read_curve(data, "damper", "rate_m_s", source)

        if np.any(np.diff(f_k) <= 0.0):
            i = int(np.argmax(np.diff(f_k) <= 0.0))
            raise ConfigError(source, f"{_TOP_KEY}.spring.force_n",
                              f"must increase strictly with deflection (not monotonic between points {i} and {i + 1})")
        if not x_k[0] <= 0.0 <= x_k[-1]:
            raise ConfigError(source, f"{_TOP_KEY}.spring.deflection_m", "must span 0 (the static position)")
        f_k0 = _interp_extrap(0.0, x_k, f_k)
        if abs(f_k0) > 1e-9 * max(1.0, float(np.max(np.abs(f_k)))):
            raise ConfigError(source, f"{_TOP_KEY}.spring.force_n",
                              f"must be 0 at deflection 0 (force beyond the static preload), got {f_k0:.6g} N")

        bad = np.nonzero(f_c * x_c < 0.0)[0]
        if bad.size:
            i = int(bad[0])
            raise ConfigError(source, f"{_TOP_KEY}.damper.force_n",
                              f"adds energy: force {f_c[i]:.6g} N at rate {x_c[i]:.6g} m/s has F*v < 0")
        if not x_c[0] <= 0.0 <= x_c[-1]:
            raise ConfigError(source, f"{_TOP_KEY}.damper.rate_m_s", "must span 0")
        f_c0 = _interp_extrap(0.0, x_c, f_c)
        if abs(f_c0) > 1e-9 * max(1.0, float(np.max(np.abs(f_c)))):
            raise ConfigError(source, f"{_TOP_KEY}.damper.force_n",
                              f"adds energy: the curve is {f_c0:.6g} N at rate 0 (must be 0)")
        # Linear extrapolation stays dissipative only if the end segments do not slope down.
        for seg, label in (((0, 1), "first"), ((-2, -1), "last")):
            if f_c[seg[1]] - f_c[seg[0]] < 0.0:
                raise ConfigError(source, f"{_TOP_KEY}.damper.force_n",
                                  f"adds energy when extrapolated: the {label} segment slopes down")

        bounds = {}
        for field in ("travel_min_m", "travel_max_m"):
            if field not in data:
                raise ConfigError(source, f"{_TOP_KEY}.{field}", "missing")
            bounds[field] = finite_number(data[field], source, f"{_TOP_KEY}.{field}")
        if not bounds["travel_min_m"] < 0.0 < bounds["travel_max_m"]:
            raise ConfigError(source, f"{_TOP_KEY}.travel_min_m",
                              f"travel bounds must satisfy travel_min_m < 0 < travel_max_m, got "
                              f"[{bounds['travel_min_m']}, {bounds['travel_max_m']}]")
        for field in ("travel_min_m", "travel_max_m"):
            if not x_k[0] <= bounds[field] <= x_k[-1]:
                raise ConfigError(source, f"{_TOP_KEY}.{field}",
                                  f"{bounds[field]} m lies outside the spring table [{x_k[0]}, {x_k[-1]}] m")
        return cls(spring_deflection_m=x_k, spring_force_table_n=f_k, damper_rate_m_s=x_c,
                   damper_force_table_n=f_c, travel_min_m=bounds["travel_min_m"],
                   travel_max_m=bounds["travel_max_m"], name=str(data.get("name", "suspension_tables")),
                   source=str(source))


def _read_curve(data: Mapping[str, Any], key: str, x_name: str,
                source: str | Path) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Read ``{x_name: [...], force_n: [...]}`` under ``data[key]`` as float arrays."""
    block = data.get(key)
    if not isinstance(block, Mapping):
        raise ConfigError(source, f"{_TOP_KEY}.{key}", f"expected a mapping with '{x_name}' and 'force_n'")
    refuse_unknown_fields(block, (x_name, "force_n"), source, f"{_TOP_KEY}.{key}")
    arrays = []
    for name in (x_name, "force_n"):
        field = f"{_TOP_KEY}.{key}.{name}"
        values = block.get(name)
        if not isinstance(values, list) or len(values) < 2:
            raise ConfigError(source, field, "expected a list of at least 2 numbers")
        arrays.append(np.array([finite_number(v, source, f"{field}[{i}]") for i, v in enumerate(values)]))
    x, f = arrays
    if len(x) != len(f):
        raise ConfigError(source, f"{_TOP_KEY}.{key}.force_n",
                          f"has {len(f)} values, {x_name} has {len(x)}")
    if np.any(np.diff(x) <= 0.0):
        i = int(np.argmax(np.diff(x) <= 0.0))
        raise ConfigError(source, f"{_TOP_KEY}.{key}.{x_name}",
                          f"must be sorted strictly increasing (points {i} and {i + 1} are not)")
    return x, f


def load_suspension_tables(path: str | Path) -> SuspensionTables:
    """Load :class:`SuspensionTables` from the ``suspension_tables:`` block of a YAML file.

    Parameters
    ----------
    path : str or Path
        For example ``config/vehicle/suspension_tables.yaml``.

    Raises
    ------
    ConfigError
        The file cannot be read, or a field is invalid (the message names it).
    """
    data = load_yaml_file(path)
    if not isinstance(data, Mapping) or _TOP_KEY not in data:
        raise ConfigError(path, _TOP_KEY, f"missing top-level '{_TOP_KEY}:' block")
    return SuspensionTables.from_mapping(data[_TOP_KEY], source=path)


def scalar_curve(x_points: ArrayLike, f_points: ArrayLike) -> Callable[[float], float]:
    """A fast plain-float version of a table curve (same interpolation and extrapolation).

    For inner loops that evaluate one value at a time (a simulator's force law), where
    numpy's per-call overhead dominates; :meth:`SuspensionTables.spring_force_n` and
    :meth:`SuspensionTables.damper_force_n` are the vectorized form.

    Parameters
    ----------
    x_points, f_points : array_like
        Sorted abscissae and values (at least 2 points).

    Returns
    -------
    callable
        ``f(x: float) -> float``.
    """
    xs = [float(v) for v in np.asarray(x_points, dtype=float)]
    fs = [float(v) for v in np.asarray(f_points, dtype=float)]
    slopes = [(fs[i + 1] - fs[i]) / (xs[i + 1] - xs[i]) for i in range(len(xs) - 1)]
    last = len(slopes) - 1

    def curve(x: float) -> float:
        i = bisect_right(xs, x) - 1
        if i < 0:
            i = 0
        elif i > last:
            i = last
        return fs[i] + slopes[i] * (x - xs[i])

    return curve
