#!/usr/bin/env python3
"""Self-tuning figures: the LPV controller against its references, scenario by scenario.

    source ros2_ws/env.sh
    python bench/self_tuning.py                     # MuJoCo, lockstep, every scenario (~4 min)
    python bench/self_tuning.py --only step,iso_c   # some of: step, iso_c, payload, cruise_pothole

Each scenario runs the demo's strategies (``config/demo/bump_comparison.yaml``) as the demo
runs them (three ``ros2 run`` processes in lockstep, recorded to MCAP) and prints, beside
the passive car, the two LTI designs and Skyhook measured in the same run:

- step (the -4 cm road step): LPV peak |z_def| against 1.1 x LTI road holding, LPV RMS
  z_s'' against LTI road holding;
- iso_c (ISO 8608 class C, 20 m/s): LPV a_w against min(passive, 1.10 x LTI comfort), and
  the ratio of the LPV's a_w to Skyhook's;
- payload (100 kg ramped in over 2 s): end-stop time of every strategy, LPV
  |final_deflection_m| against 1.25 x passive;
- cruise_pothole (class B at 20 m/s, -4 cm step at 10 s): LPV a_w over 0-9 s against
  1.05 x LTI comfort, LPV peak |z_def| after 10 s against 1.10 x LTI road holding.

The same checks are tests (tests/integration/test_self_tuning.py, test_closed_loop.py);
here they are printed with their margins.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from tempfile import TemporaryDirectory

ROOT = Path(__file__).resolve().parents[1]

SCENARIOS = {
    "step": "step_reference",
    "iso_c": "iso8608_class_c",
    "payload": "payload_100kg",
    "cruise_pothole": "cruise_pothole",
}


def _run(scenario: str, out: Path) -> dict:
    from suspension_control.analysis.run_data import load_run
    from suspension_control.cli.demo import build_run_specs, load_demo_config
    from suspension_control.experiment import run_closed_loop

    demo = load_demo_config(ROOT / "config" / "demo" / "bump_comparison.yaml")
    demo["scenario_file"] = str(ROOT / "config" / "scenarios" / f"{scenario}.yaml")
    runs = {}
    for spec in build_run_specs(demo, out / scenario):
        run_closed_loop(spec)
        runs[spec.label] = load_run(spec.bag_path, spec.label)
    return runs


def _line(name: str, value: float, bound: float, unit: str, scale: float = 1.0) -> None:
    verdict = "ok" if value <= bound else "NOT MET"
    print(f"  {name:<52s} {value * scale:9.3f} {unit:<6s} bound {bound * scale:9.3f}  {verdict}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--only", default=",".join(SCENARIOS), help="comma-separated: " + ", ".join(SCENARIOS))
    opts = parser.parse_args(argv)
    wanted = [s.strip() for s in opts.only.split(",") if s.strip()]
    unknown = [s for s in wanted if s not in SCENARIOS]
    if unknown:
        print(f"self_tuning: unknown scenario {unknown[0]!r} (known: {', '.join(SCENARIOS)})", file=sys.stderr)
        return 2
    from suspension_control.analysis.kpis import compute_kpis

    with TemporaryDirectory(prefix="self_tuning_") as tmp:
        for key in wanted:
            start = time.perf_counter()
            runs = _run(SCENARIOS[key], Path(tmp))
            lost = [label for label, data in runs.items() if data.sequence.size != data.sequence[-1] + 1]
            print(f"== {key} ({SCENARIOS[key]}, MuJoCo, lockstep; {time.perf_counter() - start:.0f} s)"
                  + (f"  WARNING: samples lost in {', '.join(lost)}" if lost else ""))
            if key == "step":
                k = {label: compute_kpis(d) for label, d in runs.items()}
                _line("LPV peak |z_def| vs 1.1 x LTI road holding", k["lpv"].peak_abs_deflection_m,
                      1.1 * k["lti_roadholding"].peak_abs_deflection_m, "mm", 1e3)
                _line("LPV RMS z_s'' vs LTI road holding", k["lpv"].rms_accel_m_s2, k["lti_roadholding"].rms_accel_m_s2,
                      "m/s^2")
            elif key == "iso_c":
                k = {label: compute_kpis(d) for label, d in runs.items()}
                a_w = {label: v.wk_rms_accel_m_s2 for label, v in k.items()}
                print("  a_w [m/s^2]: " + ", ".join(f"{label} {v:.3f}" for label, v in a_w.items()))
                _line("LPV a_w vs min(passive, 1.10 x LTI comfort)", a_w["lpv"],
                      min(a_w["passive"], 1.10 * a_w["lti_comfort"]), "m/s^2")
                print(f"  LPV a_w / Skyhook a_w: {a_w['lpv'] / a_w['skyhook']:.3f}")
            elif key == "payload":
                k = {label: compute_kpis(d, step_time_s=1.0) for label, d in runs.items()}
                for label, v in k.items():
                    print(f"  {label:<16s} final z_def {v.final_deflection_m * 1e3:7.1f} mm, peak |z_def| "
                          f"{v.peak_abs_deflection_m * 1e3:6.1f} mm, end stop {v.end_stop_time_s:.3f} s")
                _line("worst end-stop time", max(v.end_stop_time_s for v in k.values()), 0.0, "s")
                _line("LPV |final z_def| vs 1.25 x passive", abs(k["lpv"].final_deflection_m),
                      1.25 * abs(k["passive"].final_deflection_m), "mm", 1e3)
            else:
                cruise = {label: compute_kpis(d, step_time_s=10.0, window_s=(0.0, 9.0)) for label, d in runs.items()}
                event = {label: compute_kpis(d, step_time_s=10.0, window_s=(10.0, None)) for label, d in runs.items()}
                print("  a_w 0-9 s [m/s^2]: " + ", ".join(f"{label} {v.wk_rms_accel_m_s2:.3f}"
                                                         for label, v in cruise.items()))
                print("  peak |z_def| after 10 s [mm]: " + ", ".join(f"{label} {v.peak_abs_deflection_m * 1e3:.1f}"
                                                                   for label, v in event.items()))
                _line("LPV a_w 0-9 s vs 1.05 x LTI comfort", cruise["lpv"].wk_rms_accel_m_s2,
                      1.05 * cruise["lti_comfort"].wk_rms_accel_m_s2, "m/s^2")
                _line("LPV peak |z_def| after 10 s vs 1.10 x LTI road holding", event["lpv"].peak_abs_deflection_m,
                      1.10 * event["lti_roadholding"].peak_abs_deflection_m, "mm", 1e3)
    return 0


if __name__ == "__main__":
    sys.exit(main())
