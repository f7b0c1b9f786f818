"""The KITTI-style summary of one scoring run: D1 / D2 / Fl / SF x bg / fg / all, occ and noc."""

from __future__ import annotations

ROWS = ("D1", "D2", "Fl", "SF")
COLUMNS = (("bg", ""), ("fg", ""), ("all", ""), ("bg", "-noc"), ("fg", "-noc"), ("all", "-noc"))
HEADERS = ("bg (occ)", "fg (occ)", "all (occ)", "bg (noc)", "fg (noc)", "all (noc)", "density")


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


def to_markdown(metrics: dict[str, float | None], protocol: str, caption: str = "") -> str:
    header, rows = summary_rows(metrics, protocol)
    lines = [f"**{caption}**", ""] if caption else []
    lines.append("| " + " | ".join(header) + " |")
    lines.append("|" + "|".join(["---"] + ["---:"] * (len(header) - 1)) + "|")
    lines += ["| " + " | ".join(row) + " |" for row in rows]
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
