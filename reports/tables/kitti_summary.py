"""The KITTI-style summary of one scoring run: D1 / D2 / Fl / SF x bg / fg / all, occ and noc.

Flow end-point errors (``Fl-epe``, px) get a row of their own under the devkit protocol (its all-pixel
columns) and a column under the selfmonosf protocol. The Markdown form can carry the result's warnings
as a footnote and its worst frames (with links to their error images).
"""

from __future__ import annotations

from collections.abc import Sequence

ROWS = ("D1", "D2", "Fl", "SF")
COLUMNS = (("bg", ""), ("fg", ""), ("all", ""), ("bg", "-noc"), ("fg", "-noc"), ("all", "-noc"))
HEADERS = ("bg (occ)", "fg (occ)", "all (occ)", "bg (noc)", "fg (noc)", "all (noc)", "density")
EPE_ROW = "Fl-epe (px)"


def _cell(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.2f}"


def summary_rows(metrics: dict[str, float | None], protocol: str) -> tuple[list[str], list[list[str]]]:
    """(header, rows) of the summary table; outlier rates and density in percent, EPE in px."""
    if protocol == "selfmonosf":
        present = [f"{r}-all" for r in ROWS if f"{r}-all" in metrics]
        present += ["Fl-epe"] if "Fl-epe" in metrics else []
        return present, [[_cell(metrics[name]) for name in present]]
    rows = []
    for row in ROWS:
        if f"{row}-all" not in metrics:
            continue
        cells = [row] + [_cell(metrics.get(f"{row}-{col}{suffix}")) for col, suffix in COLUMNS]
        cells.append(_cell(metrics.get(f"{row}-density")))
        rows.append(cells)
    if "Fl-epe" in metrics:
        epe = {"": _cell(metrics["Fl-epe"]), "-noc": _cell(metrics.get("Fl-epe-noc"))}
        rows.append([EPE_ROW] + [epe[suffix] if col == "all" else "" for col, suffix in COLUMNS] + [""])
    return ["outliers %", *HEADERS], rows


def _frame_links(error_maps: Sequence[tuple[str, str]]) -> str:
    return ", ".join(f"[{label}]({path})" for label, path in error_maps)


def to_markdown(
    metrics: dict[str, float | None],
    protocol: str,
    caption: str = "",
    warnings: Sequence[str] = (),
    worst: tuple[str, Sequence[tuple[str, float, Sequence[tuple[str, str]]]]] | None = None,
) -> str:
    """The summary table; ``warnings`` become its footnote, ``worst`` = (metric, [(frame id, rate %,
    [(label, relative path of an error image)])]) a list of the worst frames after it."""
    header, rows = summary_rows(metrics, protocol)
    lines = [f"**{caption}**", ""] if caption else []
    lines.append("| " + " | ".join(header) + " |")
    lines.append("|" + "|".join(["---"] + ["---:"] * (len(header) - 1)) + "|")
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    if warnings:
        lines.append("")
        lines += [f"Warning: {text}  " for text in warnings]
    if worst is not None and worst[1]:
        metric, frames = worst
        with_maps = any(maps for _, _, maps in frames)
        lines += ["", f"**{len(frames)} worst frame{'s' if len(frames) != 1 else ''} by {metric}**", ""]
        lines.append(f"| frame | {metric} % |" + (" error maps |" if with_maps else ""))
        lines.append("|---|---:|" + ("---|" if with_maps else ""))
        for frame_id, rate, maps in frames:
            links = f" {_frame_links(maps)} |" if with_maps else ""
            lines.append(f"| {frame_id} | {rate:.2f} |{links}")
    return "\n".join(lines) + "\n"


def _tex_escape(text: str) -> str:
    return text.replace("%", r"\%").replace("_", r"\_").replace("&", r"\&")


def to_latex(metrics: dict[str, float | None], protocol: str, caption: str = "") -> str:
    header, rows = summary_rows(metrics, protocol)
    spec = "l" + "r" * (len(header) - 1)
    lines = [r"\begin{table}[t]", r"\centering", rf"\begin{{tabular}}{{{spec}}}", r"\toprule"]
    lines.append(" & ".join(_tex_escape(h) for h in header) + r" \\")
    lines.append(r"\midrule")
    lines += [" & ".join(_tex_escape(c) for c in row) + r" \\" for row in rows]
    lines += [r"\bottomrule", r"\end{tabular}"]
    if caption:
        lines.append(rf"\caption{{{_tex_escape(caption)}}}")
    lines.append(r"\end{table}")
    return "\n".join(lines) + "\n"


def to_text(metrics: dict[str, float | None], protocol: str) -> str:
    """A fixed-width rendering for the terminal."""
    header, rows = summary_rows(metrics, protocol)
    table = [header, *rows]
    widths = [max(len(r[i]) for r in table) for i in range(len(header))]
    return "\n".join("  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)) for r in table) + "\n"
