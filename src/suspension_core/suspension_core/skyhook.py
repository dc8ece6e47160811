"""The Skyhook law and its parameter file (``config/controllers/skyhook.yaml``).

The law is a pure function of two signals, so the runtime controller can call it:

* ``chassis_velocity_m_s`` = z_s', the absolute vertical velocity of the chassis
  (from an integrated accelerometer or an observer at run time), and
* ``deflection_rate_m_s`` = z_def' = z_s' - z_us', the suspension deflection rate.

``u = -c_sky (alpha z_s' + (1 - alpha) z_def')`` is the whole actuator force [N] (it
replaces the damper; no extra -c0 z_def' is added). alpha = 0 is a passive damper
c_sky, alpha = 1 the ideal skyhook damper. The tuning (``criterion --skyhook``) is in
:mod:`suspension_control.design.skyhook`. Plain Python, no ROS.
"""
from __future__ import annotations

from pathlib import Path

import yaml

from suspension_core.cli import write_text_atomically
from suspension_core.errors import ConfigError
from suspension_core.fields import finite_number
from suspension_core.yaml_io import load_yaml_file


def skyhook_force(chassis_velocity_m_s: float, deflection_rate_m_s: float, alpha: float, c_sky_n_s_per_m: float) -> float:
    """Skyhook actuator force ``u = -c_sky (alpha z_s' + (1 - alpha) z_def')`` [N].

    Parameters
    ----------
    chassis_velocity_m_s : float
        Absolute chassis velocity z_s' [m/s], z up.
    deflection_rate_m_s : float
        Deflection rate z_def' = z_s' - z_us' [m/s].
    alpha : float
        Share of the skyhook (absolute) damping, in [0, 1].
    c_sky_n_s_per_m : float
        Damping coefficient [N s/m], >= 0.
    """
    return -c_sky_n_s_per_m * (alpha * chassis_velocity_m_s + (1.0 - alpha) * deflection_rate_m_s)


def save_skyhook_parameters(path: str | Path, alpha: float, c_sky_n_s_per_m: float, provenance: dict) -> None:
    """Write the tuned Skyhook parameters atomically (:func:`suspension_core.cli.write_text_atomically`)."""
    path = Path(path)
    doc = {"skyhook": {"alpha": float(alpha), "c_sky_n_s_per_m": float(c_sky_n_s_per_m),
                       "law": "u = -c_sky (alpha z_s' + (1 - alpha) z_def'), total actuator force [N]",
                       "signals": {"z_s'": "chassis absolute vertical velocity [m/s]",
                                   "z_def'": "deflection rate z_s' - z_us' [m/s]"},
                       "tuning": provenance}}
    text = "# Skyhook parameters tuned by the criterion J_v (docs/design.md). Written by `criterion --skyhook`.\n"
    text += yaml.safe_dump(doc, sort_keys=False)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomically(path, text)


def load_skyhook_parameters(path: str | Path) -> tuple[float, float]:
    """Read ``(alpha, c_sky_n_s_per_m)`` from a skyhook YAML file, checking the fields."""
    data = load_yaml_file(path)
    if not isinstance(data, dict) or not isinstance(data.get("skyhook"), dict):
        raise ConfigError(path, "skyhook", "missing top-level 'skyhook:' mapping")
    block = data["skyhook"]
    alpha = finite_number(block.get("alpha"), path, "skyhook.alpha", minimum=0.0, maximum=1.0)
    c_sky_n_s_per_m = finite_number(block.get("c_sky_n_s_per_m"), path, "skyhook.c_sky_n_s_per_m", minimum=0.0)
    return alpha, c_sky_n_s_per_m
