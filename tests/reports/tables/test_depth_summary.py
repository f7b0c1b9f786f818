"""The depth-table renderer: columns, three decimals, LaTeX escaping, the protocol caption."""

from __future__ import annotations

from monosf.metrics.depth.protocols import EIGEN
from monosf.reports.tables.depth_summary import render_latex, render_markdown

RESULT = {
    "metrics": {
        "abs_rel": 0.10649,
        "sq_rel": 0.9,
        "rmse": 4.7714,
        "rmse_log": 0.2,
        "a1": 0.8675,
        "a2": 0.96,
        "a3": 0.9881,
    },
    "frames": ["a", "b"],
    "protocol": EIGEN.card(),
    "protocol_summary": EIGEN.summary(),
}


def test_markdown_row_and_caption():
    lines = render_markdown(RESULT, "self_mono_sf").splitlines()
    assert lines[0].startswith("| Method | Abs Rel | Sq Rel | RMSE | RMSE log | δ<1.25 |")
    assert lines[2] == "| self_mono_sf | 0.106 | 0.900 | 4.771 | 0.200 | 0.868 | 0.960 | 0.988 |"
    assert lines[4].startswith("2 frames; protocol eigen: GT velodyne (lidar-x)")


def test_latex_escapes_the_label_and_keeps_math():
    tex = render_latex(RESULT, "self_mono_sf 50%")
    assert r"self\_mono\_sf 50\% & 0.106 & 0.900" in tex
    assert r"$\delta{<}1.25^2$" in tex and tex.count(r"\\") == 2
    assert tex.splitlines()[0].startswith("% 2 frames; protocol eigen")
