"""Every cell of every table in the paper's LaTeX (../shared/seed) against the registry, position by
position: the experiment definitions give the row and column order, the LaTeX gives the numbers and
their markers (bold, parentheses, "(> x)", the § stereo mark). Skips when ../shared is absent."""

from __future__ import annotations

import re

import pytest
from monosf.adapters.reported.published import load_published
from monosf.bench.experiments import load_all

PAPER = ("seed", "000_3d3e4c5cbaae0af3.txt")
_TABULAR = re.compile(r"\\begin\{tabular[x*]?\}(.*?)\\end\{tabular[x*]?\}", re.S)
_RULES = re.compile(r"\\midrule(\[[^\]]*\])?|\\cmidrule(\([^)]*\))?\{[^}]*\}")


def _paper_tables(text: str) -> dict[str, list[list[str]]]:
    """label -> body rows (cells as LaTeX source) of each booktabs tabular in the paper."""
    tables = {}
    for match in _TABULAR.finditer(text):
        source = match.group(1)
        if "\\toprule" not in source:
            continue  # figure layouts
        label = re.search(r"\\label\{(table:[^}]+)\}", text[match.end() :]).group(1)
        start = source.index("\\midrule") + len("\\midrule")
        body = _RULES.sub(" ", source[start : source.index("\\bottomrule")])
        rows = [[cell.strip() for cell in line.split("&")] for line in body.split("\\\\") if "&" in line]
        tables[label] = rows
    return tables


def _parse_cell(cell: str) -> tuple[str | None, set[str]]:
    """The number as printed and its markers; None for "--"."""
    flags = set()
    if "\\bfseries" in cell or "\\textbf" in cell:
        flags.add("bold")
    if "\\gt" in cell:
        flags.add("lower-bound")
    stripped = (
        cell.replace("\\si{\\s}", "").replace("\\bfseries", "").replace("{", "").replace("}", "").strip()
    )
    if stripped.startswith("("):
        flags.add("parenthesised")
    if stripped == "--":
        return None, flags
    number = re.search(r"\d+(\.\d+)?", stripped)
    assert number is not None, cell
    return number.group(0), flags


@pytest.fixture
def paper_tables(shared):
    return _paper_tables(shared(*PAPER).read_text(encoding="utf-8"))


def test_every_paper_table_has_an_experiment(paper_tables):
    assert sorted(paper_tables) == sorted(e.paper_label for e in load_all())


@pytest.mark.parametrize("experiment", load_all(), ids=lambda e: e.id)
def test_registry_matches_latex_cell_by_cell(paper_tables, experiment):
    registry = {v.cell_key(): v for v in load_published() if v.table == experiment.id}
    latex_rows = paper_tables[experiment.paper_label]
    assert len(latex_rows) == len(experiment.rows)
    checked = 0
    for row, cells in zip(experiment.rows, latex_rows, strict=True):
        label_cells, value_cells = cells[: -len(experiment.columns)], cells[-len(experiment.columns) :]
        stereo_mark = any("\\S" in cell for cell in label_cells)
        for column, cell in zip(experiment.columns, value_cells, strict=True):
            printed, flags = _parse_cell(cell)
            key = (experiment.id, row.id, column.metric, experiment.cell_dataset(row, column))
            if printed is None:
                assert key not in registry, key
                continue
            value = registry[key]
            assert value.printed == printed, key
            assert value.value == float(printed), key
            for marker in ("bold", "parenthesised", "lower-bound"):
                assert (marker in value.flags) == (marker in flags), (key, marker)
            assert ("stereo-training" in value.flags) == stereo_mark, key
            checked += 1
    assert checked == len(registry)


def _carried(cells_by_row: list[list[str]], position: int, pattern: str) -> list[str | None]:
    """Values of a label column that \\multirow prints once per block, carried down the block."""
    values, current = [], None
    for cells in cells_by_row:
        found = re.search(pattern, cells[position])
        current = found.group(1) if found else current
        values.append(current)
    return values


def test_grid_settings_match_latex(paper_tables):
    experiment = next(e for e in load_all() if e.id == "supp_grid")
    rows = paper_tables[experiment.paper_label]
    number = r"\\tablenum(?:\[[^\]]*\])?\{([\d.]+)\}"
    smoothness, points = _carried(rows, 0, number), _carried(rows, 1, number)
    for row, sm, pt in zip(experiment.rows, smoothness, points, strict=True):
        assert row.settings == {"lambda_sf_sm": sm, "lambda_sf_pt": pt}, row.id
    for value in load_published():
        if value.table == "supp_grid":
            assert dict(value.settings) == experiment.row(value.row).settings


@pytest.mark.parametrize("table", ["table6", "table7"])
def test_row_groups_match_latex_multirow_labels(paper_tables, table):
    experiment = next(e for e in load_all() if e.id == table)
    rows = paper_tables[experiment.paper_label]
    labels = _carried(rows, 0, r"\\rotatebox\[origin=c\]\{90\}\{(\w+)\}")
    assert [experiment.group_labels[row.group] for row in experiment.rows] == labels


@pytest.mark.parametrize(
    ("table", "marks"), [("table1", ("augmentation", "camconv")), ("table2", ("occlusion", "3d_points"))]
)
def test_checkmark_settings_match_latex(paper_tables, table, marks):
    experiment = next(e for e in load_all() if e.id == table)
    for row, cells in zip(experiment.rows, paper_tables[experiment.paper_label], strict=True):
        expected = {key: "yes" if "\\cmark" in cells[i] else "no" for i, key in enumerate(marks)}
        if "Basic" in cells[0]:  # Table 2's first row spans both setting columns with its name
            expected = {key: "no" for key in marks}
        assert row.settings == expected, row.id
