"""The KITTI-style summary of one scoring run: D1 / D2 / Fl / SF x bg / fg / all, occ and noc.

Laid out here, rendered by :mod:`monosf.reports.tables.render` (``table.md`` and ``table.tex`` of a
result folder, and the summary ``monosf score`` prints).
"""

from __future__ import annotations

from monosf.reports.tables import render

ROWS = ("D1", "D2", "Fl", "SF")
COLUMNS = (("bg", ""), ("fg", ""), ("all", ""), ("bg", "-noc"), ("fg", "-noc"), ("all", "-noc"))
HEADERS = ("bg (occ)", "fg (occ)", "all (occ)", "bg (noc)", "fg (noc)", "all (noc)", "density")
_MARKDOWN = render.MarkdownStyle(left="---")
_LATEX = render.LatexStyle(font="", caption_below=True)


def _cell(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.2f}"


def summary_rows(metrics: dict[str, float | None], protocol: str) -> tuple[list[str], list[list[str]]]:
    """(header, rows) of the summary table; outlier rates and density in percent."""
    if protocol == "selfmonosf":
        present = [r for r in ROWS if f"{r}-all" in metrics]
        return [f"{r}-all" for r in present], [[_cell(metrics[f"{r}-all"]) for r in present]]
    rows = []
    for row in ROWS:
        if f"{row}-all" not in metrics:
            continue
        cells = [row] + [_cell(metrics.get(f"{row}-{col}{suffix}")) for col, suffix in COLUMNS]
        cells.append(_cell(metrics.get(f"{row}-density")))
        rows.append(cells)
    return ["outliers %", *HEADERS], rows


def summary_table(metrics: dict[str, float | None], protocol: str, caption: str = "") -> render.Table:
    """The summary as a :class:`~monosf.reports.tables.render.Table`."""
    header, rows = summary_rows(metrics, protocol)
    return render.Table(
        headers=tuple(render.Cell(h) for h in header),
        sections=(tuple(tuple(render.Cell(c) for c in row) for row in rows),),
        align="l" + "r" * (len(header) - 1),
        caption=caption,
    )


def to_markdown(metrics: dict[str, float | None], protocol: str, caption: str = "") -> str:
    return render.to_markdown(summary_table(metrics, protocol, caption), _MARKDOWN)


def to_latex(metrics: dict[str, float | None], protocol: str, caption: str = "") -> str:
    return render.to_latex(summary_table(metrics, protocol, caption), _LATEX)


def to_text(metrics: dict[str, float | None], protocol: str) -> str:
    """A fixed-width rendering for the terminal."""
    table = summary_table(metrics, protocol)
    return render.to_text(table, align="r" * len(table.align))
