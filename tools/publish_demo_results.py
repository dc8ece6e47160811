"""Copy the figures and KPI table that `make demo` produced into docs/ and the README.

    make demo && python tools/publish_demo_results.py [out/demo/report]

Rewrites the README between the markers <!-- demo-results:begin --> and
<!-- demo-results:end --> with the table of out/demo/report/kpis.md and the figures copied
to docs/figures/demo/. Nothing here is drawn or typed by hand.
"""
from __future__ import annotations

import shutil
import sys
from datetime import datetime, timezone
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BEGIN, END = "<!-- demo-results:begin -->", "<!-- demo-results:end -->"
FIGURES = ("time_series_event.png", "time_series.png", "psd.png")


def main(report_dir: Path) -> int:
    table = (report_dir / "kpis.md").read_text().strip()
    summary = (report_dir / "report.md").read_text().splitlines()
    first = next(i for i, line in enumerate(summary) if line.startswith("|"))
    end = next((i for i in range(first, len(summary)) if not summary[i].startswith("|")), len(summary))
    runs_table = "\n".join(summary[first:end])  # the first table: which run is which
    target = ROOT / "docs" / "figures" / "demo"
    target.mkdir(parents=True, exist_ok=True)
    for name in FIGURES:
        shutil.copyfile(report_dir / name, target / name)
    stamp = datetime.now(timezone.utc).strftime("%Y-%m-%d")
    block = "\n".join([
        BEGIN,
        f"Produced by `make demo` on {stamp} (MuJoCo multi-body plant, -4 cm road step at t = 5 s, "
        "lockstep: the figures are reproducible to the bit). Copied here by "
        "`python tools/publish_demo_results.py`.",
        "",
        runs_table,
        "",
        table,
        "",
        "![the runs around the step](docs/figures/demo/time_series_event.png)",
        "",
        "Whole runs: [time series](docs/figures/demo/time_series.png), "
        "[PSDs](docs/figures/demo/psd.png).",
        END,
    ])
    readme = ROOT / "README.md"
    text = readme.read_text()
    if BEGIN not in text or END not in text:
        print(f"{readme}: markers {BEGIN} / {END} not found", file=sys.stderr)
        return 1
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    tmp = readme.with_suffix(".md.tmp")
    tmp.write_text(head + block + tail)
    tmp.replace(readme)
    print(f"README.md and docs/figures/demo/ updated from {report_dir}")
    return 0


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "out" / "demo" / "report"))
