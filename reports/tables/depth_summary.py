"""The depth-error table of one result (``metrics.json`` of ``monosf score-depth``) as Markdown and LaTeX.

Columns follow the paper's Table 6: Abs Rel, Sq Rel, RMSE, RMSE log (lower is better) and the three
δ accuracies (higher is better), three decimals as monodepth2 prints them.
"""

from __future__ import annotations

COLUMNS = (
    ("abs_rel", "Abs Rel", r"Abs Rel"),
    ("sq_rel", "Sq Rel", r"Sq Rel"),
    ("rmse", "RMSE", r"RMSE"),
    ("rmse_log", "RMSE log", r"RMSE log"),
    ("a1", "δ<1.25", r"$\delta{<}1.25$"),
    ("a2", "δ<1.25²", r"$\delta{<}1.25^2$"),
    ("a3", "δ<1.25³", r"$\delta{<}1.25^3$"),
)


def _caption(result: dict) -> str:
    return f"{len(result['frames'])} frames; protocol {result.get('protocol_summary') or result['protocol']['name']}"


def render_markdown(result: dict, label: str) -> str:
    """One header row, one row for ``label``, the protocol as a caption line, then the result's warnings."""
    metrics = result["metrics"]
    header = "| Method | " + " | ".join(md for _, md, _ in COLUMNS) + " |"
    rule = "|---|" + "---:|" * len(COLUMNS)
    row = f"| {label} | " + " | ".join(f"{metrics[key]:.3f}" for key, _, _ in COLUMNS) + " |"
    warnings = [f"Warning: {text}  " for text in result.get("warnings", [])]
    return "\n".join((header, rule, row, "", _caption(result), *([""] + warnings if warnings else []))) + "\n"


def _latex_escape(text: str) -> str:
    for char, replacement in (("\\", r"\textbackslash{}"), ("&", r"\&"), ("%", r"\%"), ("_", r"\_"), ("#", r"\#"),
                              ("<", r"$<$"), (">", r"$>$")):  # fmt: skip
        text = text.replace(char, replacement)
    return text


def render_latex(result: dict, label: str) -> str:
    """A booktabs ``tabular`` with the same row, the protocol as a comment."""
    metrics = result["metrics"]
    lines = [
        f"% {_caption(result)}",
        r"\begin{tabular}{l" + "r" * len(COLUMNS) + "}",
        r"\toprule",
        "Method & " + " & ".join(tex for _, _, tex in COLUMNS) + r" \\",
        r"\midrule",
        _latex_escape(label) + " & " + " & ".join(f"{metrics[key]:.3f}" for key, _, _ in COLUMNS) + r" \\",
        r"\bottomrule",
        r"\end{tabular}",
    ]
    return "\n".join(lines) + "\n"
