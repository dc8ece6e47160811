"""Run analysis of quarter-car and full-vehicle bags: load recorded runs, check their
integrity (gaps, duplicates, timeouts, foreign publishers), KPIs (ISO 2631-1 Wk and We,
travel, road holding, effort, chassis pitch and roll), the actuator's power and energy and the
semi-active damper's check (dissipative, inside its map), figures and reports. Plain Python
(numpy, scipy, matplotlib Agg), no ROS import.

The names below are imported from their modules when first used, so that importing one
module imports only what that module needs: ``suspension_control.analysis.kpis`` does not
import matplotlib (figures.py does), while reading a bag (run_data.py) needs mcap.
"""
from __future__ import annotations

import importlib
from typing import Any

#: Public name -> the module of this package that defines it.
_HOMES: dict[str, str] = {
    **dict.fromkeys(("ActuatorKpis", "DamperCheck", "check_damper", "compute_actuator_kpis", "is_semi_active"),
                    "actuator"),
    **dict.fromkeys(("RunIntegrity", "check_bag", "check_integrity", "check_streams"), "integrity"),
    **dict.fromkeys(("vibration_total_value", "we_frequency_response", "we_sos", "we_weighted",
                     "wk_frequency_response", "wk_sos", "wk_weighted", "wk_weighted_rms"), "iso2631"),
    **dict.fromkeys(("ChassisKpis", "RunKpis", "compute_chassis_kpis", "compute_kpis", "detect_step_time", "rms",
                     "settling_time"), "kpis"),
    **dict.fromkeys(("AnalysisResult", "FullVehicleAnalysisResult", "analyze_bags", "analyze_full_vehicle_bags",
                     "actuator_table_csv", "damper_check_text",
                     "full_vehicle_tables_text", "integrity_table_csv", "integrity_table_markdown",
                     "integrity_table_text", "kpi_table_csv", "kpi_table_markdown", "kpi_table_text"), "report"),
    **dict.fromkeys(("ChassisData", "FullVehicleRun", "RecordedStreams", "RunData", "RunDataError",
                     "is_full_vehicle_bag", "load_full_vehicle_run", "load_run"), "run_data"),
}

__all__ = sorted(_HOMES)


def __getattr__(name: str) -> Any:
    home = _HOMES.get(name)
    if home is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{home}"), name)
    globals()[name] = value  # once imported, an ordinary attribute
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
