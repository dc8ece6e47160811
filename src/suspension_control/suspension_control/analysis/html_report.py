"""``report.html``: the report's blocks (:mod:`.document`) as one self-contained HTML file.

The tables are those of ``report.md``, cell for cell, and sort on a click on a column's
header (a few lines of inline JavaScript: numbers by value, ``n/a`` last). The PNG figures
are inline (base64 data URIs). The time series are an interactive plotly figure (zoom, pan,
hover, a click on a legend entry hides a run) with plotly.js embedded, so the file opens
without a network; each trace is decimated to at most :data:`MAX_POINTS_PER_TRACE` points
by keeping the minimum and the maximum of each of ``MAX_POINTS_PER_TRACE / 2`` equal slices
of the run (:func:`decimate_min_max`): peaks survive, and the file's size does not grow with
the run's length (about 5 MB, most of it plotly.js).
"""
from __future__ import annotations

import base64
import html
from pathlib import Path
from typing import Sequence

import numpy as np

from .document import Block, Bullets, Figures, Heading, Interactive, Paragraph, Table
from .run_data import FullVehicleRun, RunData

#: The most points an interactive trace keeps (a 10 s run at 1 kHz has 10 001).
MAX_POINTS_PER_TRACE = 2000

# The report's look: readable tables, figures at most the page's width.
_STYLE = """
body { font-family: system-ui, sans-serif; margin: 1.5em auto; max-width: 1400px; padding: 0 1em; color: #222; }
table { border-collapse: collapse; margin: 0.8em 0; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; }
th { background: #f0f0f0; cursor: pointer; user-select: none; }
th[aria-sort=ascending]::after { content: " \\25B2"; }
th[aria-sort=descending]::after { content: " \\25BC"; }
td.r { text-align: right; font-variant-numeric: tabular-nums; }
tbody tr:nth-child(even) { background: #fafafa; }
figure { margin: 1em 0; }
figure img { max-width: 100%; height: auto; }
figcaption { color: #555; font-size: 0.9em; }
"""

# A click on a header sorts the rows by that column (again: the other way); non-numbers after numbers.
_SORT_SCRIPT = """
document.querySelectorAll("table.sortable th").forEach(function (th) {
  th.addEventListener("click", function () {
    var table = th.closest("table"), body = table.tBodies[0];
    var column = Array.prototype.indexOf.call(th.parentNode.children, th);
    var ascending = th.getAttribute("aria-sort") !== "ascending";
    table.querySelectorAll("th").forEach(function (h) { h.removeAttribute("aria-sort"); });
    th.setAttribute("aria-sort", ascending ? "ascending" : "descending");
    function key(row) {
      var text = row.cells[column].textContent.trim(), value = Number(text);
      return text !== "" && isFinite(value) ? value : text;
    }
    var rows = Array.prototype.slice.call(body.rows);
    rows.sort(function (a, b) {
      var x = key(a), y = key(b), xn = typeof x === "number", yn = typeof y === "number";
      if (xn !== yn) { return xn ? -1 : 1; }
      var order = xn ? x - y : x.localeCompare(y);
      return ascending ? order : -order;
    });
    rows.forEach(function (row) { body.appendChild(row); });
  });
});
"""


def decimate_min_max(time_s: np.ndarray, values: np.ndarray,
                     max_points: int = MAX_POINTS_PER_TRACE) -> tuple[np.ndarray, np.ndarray]:
    """At most ``max_points`` samples of a trace: the minimum and maximum of each of ``max_points // 2`` slices.

    A trace that is short enough is returned as it is. The first and last samples are kept;
    NaN samples (no data) are kept only where a slice holds nothing else.
    """
    n = values.size
    if n <= max_points:
        return time_s, values
    slices = max(1, (max_points - 2) // 2)
    size = -(-n // slices)  # ceil: every sample in one slice
    padded = np.concatenate([values, np.full(slices * size - n, np.nan)]).reshape(slices, size)
    finite = np.isfinite(padded)
    low = np.argmin(np.where(finite, padded, np.inf), axis=1)
    high = np.argmax(np.where(finite, padded, -np.inf), axis=1)
    start = np.arange(slices) * size
    keep = np.unique(np.concatenate([[0, n - 1], start + low, start + high]))
    keep = keep[keep < n]
    return time_s[keep], values[keep]


def _plain_label(label: str) -> str:
    # matplotlib's mathtext squares of figures.py, as plain text for plotly
    return label.replace("$^2$", "²")


def _subplots(rows: int, cols: int, titles: Sequence[str]):
    from plotly.subplots import make_subplots  # plotly only when drawing

    fig = make_subplots(rows=rows, cols=cols, shared_xaxes=True, vertical_spacing=0.03, horizontal_spacing=0.06)
    fig.update_layout(height=260 * rows, margin={"l": 70, "r": 20, "t": 40, "b": 50}, hovermode="x unified",
                      legend={"orientation": "h", "y": 1.02, "yanchor": "bottom"}, template="plotly_white")
    for index, title in enumerate(titles):
        fig.update_yaxes(title_text=title, row=index // cols + 1, col=index % cols + 1)
    for col in range(1, cols + 1):
        fig.update_xaxes(title_text="time [s]", row=rows, col=col)
    return fig


def _add_trace(fig, run_index: int, label: str, time_s: np.ndarray, values: np.ndarray, row: int, col: int,
               first: bool) -> None:
    import plotly.graph_objects as go
    from plotly.colors import qualitative

    t, y = decimate_min_max(np.asarray(time_s, dtype=float), np.asarray(values, dtype=float))
    # float32: half the bytes, and more digits than a screen shows
    fig.add_trace(go.Scatter(x=t.astype(np.float32), y=y.astype(np.float32), name=label, legendgroup=label,
                               showlegend=first, mode="lines", line={"width": 1.2,
                                                                     "color": qualitative.D3[run_index % 10]}),
                  row=row, col=col)


def _interactive(fig, div_id: str) -> Interactive:
    return Interactive(fig.to_html(full_html=False, include_plotlyjs=True, div_id=div_id,
                                   config={"displaylogo": False, "responsive": True}))


def time_series_plot(runs: Sequence[RunData]) -> Interactive:
    """z_s, z_s'', z_def (with the travel bounds), rho and the force of every run: one interactive figure."""
    from .figures import TIME_SERIES  # the signals of time_series.png

    fig = _subplots(len(TIME_SERIES), 1, [_plain_label(ylabel) for _, ylabel, _ in TIME_SERIES])
    for row, (_, ylabel, accessor) in enumerate(TIME_SERIES, start=1):
        drawn = False
        for index, run in enumerate(runs):
            t, y = accessor(run)
            if len(t) and np.any(np.isfinite(y)):
                _add_trace(fig, index, run.label, t, y, row, 1, first=row == 1)
                drawn = True
        if not drawn:  # e.g. rho of strategies without scheduling
            fig.add_annotation(text="no data", xref="x domain", yref="y domain", x=0.5, y=0.5, showarrow=False,
                               font={"color": "grey"}, row=row, col=1)
        if ylabel.startswith("z_def") and runs:
            for bound in (runs[0].travel_min_m, runs[0].travel_max_m):
                if bound.size:
                    fig.add_hline(y=float(bound[0]), line={"color": "grey", "dash": "dot", "width": 1}, row=row, col=1)
    return _interactive(fig, "time-series")


def chassis_plot(runs: Sequence[FullVehicleRun]) -> Interactive:
    """Heave, pitch and roll and their rates of every run (as chassis.png): one interactive figure."""
    from .figures import CHASSIS_SERIES

    fig = _subplots(len(CHASSIS_SERIES), 2, [ylabel for pair in CHASSIS_SERIES for ylabel, _, _ in pair])
    for row, pair in enumerate(CHASSIS_SERIES, start=1):
        for col, (_, scale, name) in enumerate(pair, start=1):
            for index, run in enumerate(runs):
                _add_trace(fig, index, run.label, run.chassis.time_s, scale * run.chassis.signals[name], row, col,
                           first=row == 1 and col == 1)
    return _interactive(fig, "chassis-series")


def _table(table: Table) -> str:
    head = "".join(f"<th scope=\"col\">{html.escape(h)}</th>" for h in table.header)
    body = "".join("<tr>" + "".join(f"<td class=\"{a}\">{html.escape(cell)}</td>" for a, cell in zip(table.align, row))
                   + "</tr>\n" for row in table.rows)
    return (f"<table id=\"{html.escape(table.table_id)}\" class=\"sortable\">\n<thead><tr>{head}</tr></thead>\n"
            f"<tbody>\n{body}</tbody>\n</table>")


def _figures(figures: Figures, folder: Path) -> str:
    parts = []
    for caption, path in figures.images:
        data = base64.b64encode((folder / path).read_bytes()).decode("ascii")
        parts.append(f"<figure><img alt=\"{html.escape(caption)}\" src=\"data:image/png;base64,{data}\">"
                     f"<figcaption>{html.escape(caption)}</figcaption></figure>")
    return "\n".join(parts)


def _block(block: Block, folder: Path) -> str:
    if isinstance(block, Heading):
        return f"<h{block.level}>{html.escape(block.text)}</h{block.level}>"
    if isinstance(block, Paragraph):
        text = html.escape(block.text)
        return f"<p><strong>{text}</strong></p>" if block.strong else f"<p>{text}</p>"
    if isinstance(block, Table):
        return _table(block)
    if isinstance(block, Bullets):
        if not block.items:
            return f"<p>{html.escape(block.empty)}</p>"
        return "<ul>\n" + "".join(f"<li>{html.escape(item)}</li>\n" for item in block.items) + "</ul>"
    if isinstance(block, Figures):
        return _figures(block, folder)
    if isinstance(block, Interactive):
        return block.html
    raise TypeError(f"not a report block: {block!r}")


def render_html(blocks: Sequence[Block], folder: Path) -> str:
    """The self-contained HTML page of ``blocks``; ``folder``: where the figures' PNG files are.

    The page's title is the first heading's text.
    """
    title = next((b.text for b in blocks if isinstance(b, Heading)), "Report")
    body = "\n".join(_block(block, folder) for block in blocks)
    return (f"<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
            f"<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
            f"<title>{html.escape(title)}</title>\n<style>{_STYLE}</style>\n</head>\n<body>\n{body}\n"
            f"<script>{_SORT_SCRIPT}</script>\n</body>\n</html>\n")


def with_interactive(blocks: Sequence[Block], plot: Interactive, heading: str) -> list[Block]:
    """``blocks`` with ``plot`` under ``heading`` before the figures (or at the end)."""
    where = next((i for i, b in enumerate(blocks) if isinstance(b, Heading) and b.text in ("Figures", "Problems")),
                 len(blocks))
    return [*blocks[:where], Heading(2, heading), plot, *blocks[where:]]
