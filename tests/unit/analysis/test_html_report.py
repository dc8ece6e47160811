"""report.html from the blocks of report.md: the same cells, the interactive traces decimated."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from suspension_control.analysis import analyze_bags
from suspension_control.analysis.document import Bullets, Heading, Paragraph, Table, markdown
from suspension_control.analysis.html_report import decimate_min_max, render_html
from suspension_control.analysis.synthetic import simulate_step, write_synthetic_bag


def test_decimation_keeps_every_peak_and_bounds_the_points() -> None:
    t = np.arange(600_001) * 1e-3  # 10 minutes at 1 kHz
    y = np.sin(2 * np.pi * 0.1 * t)
    y[123_457], y[400_001], y[7] = 5.0, -7.0, np.nan
    td, yd = decimate_min_max(t, y, 2000)
    assert td.size <= 2000 and np.all(np.diff(td) > 0)
    assert 5.0 in yd and -7.0 in yd and td[0] == 0.0 and td[-1] == t[-1]
    assert np.nanmax(yd[yd < 2]) > 0.999 and np.nanmin(yd[yd > -2]) < -0.999
    short = np.arange(10.0)
    assert decimate_min_max(short, short)[1] is short


def test_blocks_give_the_markdown_and_the_html_of_the_same_cells(tmp_path: Path) -> None:
    table = Table("kpis", ("run", "peak |x| [m]"), [["a<b", "1.5"], ["c", "n/a"]], "lr")
    blocks = [Heading(1, "Title"), table, Bullets([], empty="None."), Paragraph("late", strong=True)]
    assert markdown(blocks) == ("# Title\n\n| run | peak \\|x\\| [m] |\n|---|---:|\n| a<b | 1.5 |\n| c | n/a |\n\n"
                                "None.\n\n**late**\n")
    page = render_html(blocks, tmp_path)
    assert "<title>Title</title>" in page and '<table id="kpis" class="sortable">' in page
    assert '<td class="l">a&lt;b</td><td class="r">1.5</td>' in page and "<strong>late</strong>" in page


def test_report_html_holds_every_table_of_report_md_without_figures(tmp_path: Path) -> None:
    bag = tmp_path / "passive.mcap"
    write_synthetic_bag(bag, simulate_step(duration_s=2.0, step_time_s=0.5), strategy="passive")
    out = tmp_path / "report"
    result = analyze_bags([bag], out, figures=False)
    page = (out / "report.html").read_text()
    assert out / "report.html" in result.files and "plotly" not in page  # no figures: no plot, small
    assert len(page) < 20_000
    md_rows = [line for line in (out / "report.md").read_text().splitlines() if line.startswith("| ") and
               not line.startswith("| run |")]
    html_rows = re.findall(r"<tr>(<td.*?)</tr>", page)
    assert len(html_rows) == len(md_rows) == 3  # the runs, integrity and KPI tables
    for md, row in zip(md_rows, html_rows):
        assert [c.strip() for c in md.strip("|").split(" | ")] == re.findall(r">([^<]*)</td>", row)
