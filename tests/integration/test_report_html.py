"""report.html in a real browser: headless Chromium (Debian's chromium package) renders the
report of two synthetic runs; the screenshot is not blank, the KPI table and its values are in
the rendered page, plotly.js (embedded, no network) drew the interactive figure, and a click on
a KPI column's header sorts the rows.
"""
from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from matplotlib import image

from suspension_control.analysis import analyze_bags
from suspension_control.analysis.synthetic import simulate_step, write_synthetic_bag

CHROMIUM = shutil.which("chromium")
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed (Debian: apt-get install "
                                "chromium; CI's .ci/run installs it)")


def _chromium(tmp_path: Path, page: Path, *args: str) -> subprocess.CompletedProcess:
    # --no-sandbox: CI runs as root; a profile of its own: runs beside a developer's browser.
    # --virtual-time-budget: the page's scripts (plotly) have run before the DOM or pixels are taken.
    return subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
                           f"--user-data-dir={tmp_path / 'profile'}", "--virtual-time-budget=10000", *args,
                           page.as_uri()], capture_output=True, text=True, timeout=90, check=True)


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    folder = tmp_path_factory.mktemp("html_report")
    bags = []
    for label, scale in (("passive", 1.0), ("soft", 0.4)):
        bags.append(folder / f"{label}.mcap")
        write_synthetic_bag(bags[-1], simulate_step(duration_s=3.0, step_time_s=1.0, damping_scale=scale),
                            strategy=label)
    return analyze_bags(bags, folder / "report")


def test_the_report_renders_with_its_kpi_table_and_the_interactive_figure(report, tmp_path: Path) -> None:
    page = report.output_dir / "report.html"
    dom = _chromium(tmp_path, page, "--dump-dom").stdout
    table = re.search(r'<table id="kpis".*?</table>', dom, re.S)
    assert table is not None, "no KPI table in the rendered page"
    for k in report.kpis:
        assert f"<td class=\"l\">{k.label}</td>" in table.group(0)
        assert f">{k.wk_rms_accel_m_s2:.3f}<" in table.group(0) and f">{k.rms_accel_m_s2:.3f}<" in table.group(0)
    assert 'id="integrity"' in dom and 'id="runs"' in dom
    # plotly.js ran from the file itself: it drew its SVG with a trace per run
    assert 'class="main-svg"' in dom and dom.count('class="trace scatter') >= 2 * len(report.kpis)
    assert "data:image/png;base64," in dom  # the PNG figures inline
    # nothing loaded from a network (plotly's own links to its site are no loads)
    assert not re.search(r'src="https?:|<link[^>]+href="https?:|@import', dom)


def test_the_screenshot_is_not_blank(report, tmp_path: Path) -> None:
    shot = tmp_path / "report.png"
    _chromium(tmp_path, report.output_dir / "report.html", "--window-size=1280,2000", f"--screenshot={shot}")
    pixels = image.imread(shot)[..., :3]
    assert pixels.shape[:2] == (2000, 1280)
    # text, tables and curves on white: many pixels far from the background
    assert pixels.std() > 0.05 and np.mean(pixels.min(axis=2) < 0.5) > 0.01


def test_a_click_on_a_kpi_header_sorts_the_rows(report, tmp_path: Path) -> None:
    # The report's own page, with a click on the a_w header (the 4th column) once loaded.
    html = (report.output_dir / "report.html").read_text()
    click = "<script>document.querySelector('#kpis th:nth-child(4)').click();</script>\n</body>"
    page = tmp_path / "clicked.html"
    page.write_text(html.replace("</body>", click))
    dom = _chromium(tmp_path, page, "--dump-dom").stdout
    table = re.search(r'<table id="kpis".*?</table>', dom, re.S).group(0)
    shown = re.findall(r'<tr><td class="l">([^<]+)</td>', table)
    ascending = [k.label for k in sorted(report.kpis, key=lambda k: k.wk_rms_accel_m_s2)]
    assert shown == ascending and shown != [k.label for k in report.kpis]
    assert 'aria-sort="ascending"' in table
