"""Run analysis: load recorded runs, KPIs (ISO 2631-1 Wk, travel, road holding, effort),
figures and reports. Plain Python (numpy, scipy, matplotlib Agg), no ROS import."""
from .iso2631 import wk_frequency_response, wk_sos, wk_weighted, wk_weighted_rms
from .kpis import RunKpis, compute_kpis, detect_step_time, rms, settling_time
from .report import AnalysisResult, analyze_bags, kpi_table_csv, kpi_table_markdown, kpi_table_text
from .run_data import RunData, RunDataError, load_run

__all__ = [
    "AnalysisResult", "RunData", "RunDataError", "RunKpis", "analyze_bags", "compute_kpis",
    "detect_step_time", "kpi_table_csv", "kpi_table_markdown", "kpi_table_text", "load_run", "rms",
    "settling_time", "wk_frequency_response", "wk_sos", "wk_weighted", "wk_weighted_rms",
]
