"""Run analysis: load recorded runs, check their integrity (gaps, duplicates, timeouts,
foreign publishers), KPIs (ISO 2631-1 Wk, travel, road holding, effort), figures and
reports. Plain Python (numpy, scipy, matplotlib Agg), no ROS import."""
from .integrity import RunIntegrity, check_bag, check_integrity, check_streams
from .iso2631 import wk_frequency_response, wk_sos, wk_weighted, wk_weighted_rms
from .kpis import RunKpis, compute_kpis, detect_step_time, rms, settling_time
from .report import (AnalysisResult, analyze_bags, integrity_table_csv, integrity_table_markdown,
                     integrity_table_text, kpi_table_csv, kpi_table_markdown, kpi_table_text)
from .run_data import RecordedStreams, RunData, RunDataError, load_run

__all__ = [
    "AnalysisResult", "RecordedStreams", "RunData", "RunDataError", "RunIntegrity", "RunKpis", "analyze_bags",
    "check_bag", "check_integrity", "check_streams", "compute_kpis", "detect_step_time", "integrity_table_csv",
    "integrity_table_markdown", "integrity_table_text", "kpi_table_csv", "kpi_table_markdown", "kpi_table_text",
    "load_run", "rms", "settling_time", "wk_frequency_response", "wk_sos", "wk_weighted", "wk_weighted_rms",
]
