"""The blocks a report is made of, and their Markdown.

A report (``report.md``, ``report.html``: :mod:`.report`, :mod:`.html_report`) is a list of
blocks: headings, paragraphs, tables, bullet lists, figures. Both files are rendered from the
same list, so the HTML shows the very cells of the Markdown. :func:`markdown` joins the
blocks' Markdown with one blank line between blocks; each block's ends with one newline.
An :class:`Interactive` block (a plotly figure) exists in the HTML only.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence, Union


@dataclass(frozen=True)
class Heading:
    """``#`` (level 1) to ``###`` (level 3)."""

    level: int
    text: str

    def markdown(self) -> str:
        return "#" * self.level + " " + self.text + "\n"


@dataclass(frozen=True)
class Paragraph:
    """A paragraph of text; ``strong``: bold (a warning)."""

    text: str
    strong: bool = False

    def markdown(self) -> str:
        return (f"**{self.text}**" if self.strong else self.text) + "\n"


@dataclass(frozen=True)
class Table:
    """A table of formatted cells: ``align`` one letter per column, ``l`` (text) or ``r`` (numbers).

    ``table_id`` names the table in the HTML (``<table id=...>``).
    """

    table_id: str
    header: tuple[str, ...]
    rows: list[list[str]]
    align: str

    def __post_init__(self) -> None:
        if len(self.align) != len(self.header):
            raise ValueError(f"table {self.table_id}: {len(self.align)} alignments for {len(self.header)} columns")

    def markdown(self) -> str:
        # A "|" inside a cell would end it: escape the |x| of the headers.
        header = "| " + " | ".join(h.replace("|", "\\|") for h in self.header) + " |"
        rule = "|" + "".join("---:|" if a == "r" else "---|" for a in self.align)
        return "\n".join([header, rule, *("| " + " | ".join(r) + " |" for r in self.rows)]) + "\n"


@dataclass(frozen=True)
class Bullets:
    """A bullet list; ``empty``: the sentence shown when it has no item."""

    items: list[str]
    empty: str = ""

    def markdown(self) -> str:
        return "\n".join(f"- {item}" for item in self.items) + "\n" if self.items else self.empty + "\n"


@dataclass(frozen=True)
class Figures:
    """PNG figures: (caption, path relative to the report's folder) each."""

    images: list[tuple[str, str]] = field(default_factory=list)

    def markdown(self) -> str:
        return "".join(f"![{caption}]({path})\n" for caption, path in self.images)


@dataclass(frozen=True)
class Interactive:
    """An interactive figure of the HTML report: a ``<div>`` of plotly (none in the Markdown)."""

    html: str

    def markdown(self) -> None:
        return None


Block = Union[Heading, Paragraph, Table, Bullets, Figures, Interactive]


def markdown(blocks: Sequence[Block]) -> str:
    """The Markdown of ``blocks``: each block's, a blank line between two blocks."""
    return "\n".join(text for text in (block.markdown() for block in blocks) if text is not None)
