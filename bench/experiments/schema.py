"""Experiment definitions: one declarative TOML file per table of the paper (``table1.toml`` ...
``table7.toml``, ``supp_grid.toml``, ``supp_decoder_split.toml`` in this folder), loaded and checked here.

A file says what the table is made of; nothing here runs anything::

    id = "table4"                       # the file's stem
    title = "..."                       # caption text
    paper_label = "table:..."           # the \\label of the table in the paper's LaTeX
    bold = "group"                      # best value bold per "table", per "group" (section) or "none"
    group_header = "Split"              # optional: show row groups in a first column with this header
    group_labels = { kitti-split = "KITTI" }   # optional display names of row groups

    [[settings]]                        # optional setting columns of ablation tables
    key = "augmentation"                # key in each row's settings
    header = "Aug."

    [[columns]]                         # one per metric column, in the paper's order
    metric = "D1-all"                   # result-JSON metric name
    header = "D1-all"                   # as the paper prints it; header_tex for LaTeX (optional)
    id = "D1-all"                       # optional, defaults to metric; unique in the file
    run = "sceneflow"                   # optional: which run of a row measures it (default: its only run)
    data = "kitti-2015-test"            # optional: dataset of this column for rows without runs
    header_group = "Train"              # optional: spanning header above the column
    decimals = 2                        # optional, default from the metric
    delta = true                        # optional: show measured - reported (false for runtime)
    bold = true                         # optional: take part in best-value bolding

    [[rows]]                            # in the paper's order
    id = "self-mono-sf"                 # unique in the file; the results folder name
    label = "Self-Mono-SF (Ours)"
    group = "unsupervised"              # optional section
    data = "kitti-2015-train"           # dataset of the row's cells (default of its runs)
    settings = { augmentation = "yes" } # optional
    adapter = "reported:df-net"         # rows of other papers: a reported adapter, and no runs

    [rows.runs.sceneflow]               # rows the suite can measure: one or more named runs
    adapter = "selfmonosf"
    checkpoint = "full_model_kitti/checkpoint_kitti_split.ckpt"   # official archive name
    protocol = "selfmonosf"             # kitti scene flow: selfmonosf | devkit; depth: kitti-2015 | eigen-selfmonosf
    data = "..."                        # optional, defaults to the row's data
    options = { }                       # optional adapter options
    unreleased = "why"                  # instead of checkpoint: the weights were never published

Each (row, column) cell is matched to the published-results registry by (table, row, metric, dataset),
where dataset is the column's ``data``, else the cell's run's ``data``, else the row's ``data``.
Every problem raises :class:`~monosf.metrics.errors.InputError` naming the file and the key.
"""

from __future__ import annotations

import difflib
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from monosf.adapters.reported.published import TABLE_NUMBERS, TABLES
from monosf.metrics.directions import direction, known_metrics
from monosf.metrics.errors import InputError

DATASETS = {
    "kitti-2015-train": "KITTI Scene Flow 2015 training, 200 frames with ground truth",
    "kitti-2015-test": "KITTI Scene Flow 2015 test, 200 frames; ground truth withheld (benchmark server)",
    "kitti-eigen-test": "Eigen test split of KITTI raw, 697 frames, velodyne depth",
    "synthetic": "procedural KITTI-format scene with exact GT (monosf.bench.data.synthetic_scene), made by `monosf demo`",
}
PROTOCOLS = {
    "selfmonosf": "KITTI scene flow outliers as the official Self-Mono-SF evaluator computes them",
    "devkit": "KITTI scene flow outliers as the official KITTI 2015 devkit (and the server) computes them",
    "kitti-2015": "depth errors on the 200 KITTI Scene Flow training frames (Self-Mono-SF 'KITTI split')",
    "eigen-selfmonosf": "depth errors on the Eigen test split, Self-Mono-SF's Eval_MonoDepth_Eigen",
}
BOLD_SCOPES = ("table", "group", "none")
REPORTED_PREFIX = "reported:"

_TOP_KEYS = {
    "id",
    "title",
    "paper_label",
    "bold",
    "group_header",
    "group_labels",
    "settings",
    "columns",
    "rows",
}
_SETTING_KEYS = {"key", "header", "header_tex"}
_COLUMN_KEYS = {
    "id",
    "metric",
    "header",
    "header_tex",
    "run",
    "data",
    "header_group",
    "decimals",
    "delta",
    "bold",
}
_ROW_KEYS = {"id", "label", "group", "data", "settings", "adapter", "runs"}
_RUN_KEYS = {"adapter", "checkpoint", "protocol", "data", "options", "unreleased"}


@dataclass(frozen=True)
class Run:
    """One evaluation that yields some of a row's numbers: an adapter, its weights, data and protocol."""

    name: str
    adapter: str
    checkpoint: str | None
    data: str
    protocol: str
    options: dict[str, Any] = field(default_factory=dict)
    unreleased: str | None = None


@dataclass(frozen=True)
class Row:
    id: str
    label: str
    group: str
    data: str | None
    settings: dict[str, str]
    adapter: str | None  # reported:<slug> for rows that are only published numbers
    runs: dict[str, Run]

    @property
    def measurable(self) -> bool:
        return bool(self.runs)


@dataclass(frozen=True)
class Column:
    id: str
    metric: str
    header: str
    header_tex: str
    run: str | None
    data: str | None
    header_group: str
    decimals: int | None
    delta: bool
    bold: bool


@dataclass(frozen=True)
class SettingColumn:
    key: str
    header: str
    header_tex: str


@dataclass(frozen=True)
class Experiment:
    id: str
    title: str
    paper_label: str
    bold: str
    group_header: str
    group_labels: dict[str, str]
    settings: tuple[SettingColumn, ...]
    columns: tuple[Column, ...]
    rows: tuple[Row, ...]
    path: str

    def run_for(self, row: Row, column: Column) -> Run | None:
        """The run whose result holds this cell, or None (a reported-only row, or a row that lacks that run)."""
        if column.run is not None:
            return row.runs.get(column.run)
        if len(row.runs) == 1:
            return next(iter(row.runs.values()))
        return None

    def cell_dataset(self, row: Row, column: Column) -> str:
        """Where this cell's number is measured: column data, else its run's data, else the row's."""
        if column.data is not None:
            return column.data
        run = self.run_for(row, column)
        if run is not None:
            return run.data
        assert row.data is not None  # checked when loading
        return row.data

    def row(self, row_id: str) -> Row:
        for row in self.rows:
            if row.id == row_id:
                return row
        raise InputError(f"{self.path}: no row {row_id!r}")


def _require(table: dict, key: str, where: str, kind: type | tuple[type, ...] = str) -> Any:
    if key not in table:
        raise InputError(f"{where}: missing key {key!r}")
    return _typed(table[key], key, where, kind)


def _typed(value: Any, key: str, where: str, kind: type | tuple[type, ...]) -> Any:
    # bool is an int in Python; TOML keeps them apart, so must we.
    if not isinstance(value, kind) or (isinstance(value, bool) and bool not in _as_tuple(kind)):
        names = " or ".join(k.__name__ for k in _as_tuple(kind))
        raise InputError(f"{where}: key {key!r} must be {names}, not {type(value).__name__}")
    if isinstance(value, str) and not value.strip() and key not in ("header_tex",):
        raise InputError(f"{where}: key {key!r} is empty")
    return value


def _as_tuple(kind: type | tuple[type, ...]) -> tuple[type, ...]:
    return kind if isinstance(kind, tuple) else (kind,)


def _optional(table: dict, key: str, where: str, kind: type | tuple[type, ...], default: Any) -> Any:
    return _typed(table[key], key, where, kind) if key in table else default


def _no_unknown_keys(table: dict, allowed: set[str], where: str) -> None:
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise InputError(f"{where}: unknown key {unknown[0]!r} (allowed: {', '.join(sorted(allowed))})")


def _known(value: str, vocabulary: dict[str, str], key: str, where: str) -> str:
    if value not in vocabulary:
        raise InputError(f"{where}: {key} {value!r} is not one of {', '.join(vocabulary)}")
    return value


def _known_metric(metric: str, where: str) -> str:
    """A column's metric must be one the suite writes; a typo would render as "--" in every row."""
    if direction(metric) is not None:
        return metric
    close = difflib.get_close_matches(metric, known_metrics(), n=3, cutoff=0.6)
    hint = f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ""
    raise InputError(
        f"{where}: unknown metric {metric!r}{hint} (known: D1|D2|Fl|SF-bg|fg|all[-est][-noc], "
        f"<X>-density[-noc], Fl-epe, runtime, abs_rel, sq_rel, rmse, rmse_log, a1, a2, a3)"
    )


def _string_dict(value: Any, key: str, where: str) -> dict[str, str]:
    table = _typed(value, key, where, dict)
    for item_key, item in table.items():
        _typed(item, f"{key}.{item_key}", where, str)
    return dict(table)


def _parse_run(name: str, table: Any, row_data: str | None, where: str) -> Run:
    table = _typed(table, f"runs.{name}", where, dict)
    where = f"{where}.runs.{name}"
    _no_unknown_keys(table, _RUN_KEYS, where)
    adapter = _require(table, "adapter", where)
    if adapter.startswith(REPORTED_PREFIX):
        raise InputError(f"{where}: adapter {adapter!r} holds published numbers only and cannot be a run")
    checkpoint = _optional(table, "checkpoint", where, str, None)
    unreleased = _optional(table, "unreleased", where, str, None)
    if checkpoint is not None and unreleased is not None:
        raise InputError(f"{where}: give 'checkpoint' (archive file name) or 'unreleased' (why), not both")
    # Neither: the adapter needs no weights (baselines, existing prediction folders).
    data = _optional(table, "data", where, str, row_data)
    if data is None:
        raise InputError(f"{where}: missing key 'data' (and the row has none)")
    return Run(
        name=name,
        adapter=adapter,
        checkpoint=checkpoint,
        data=_known(data, DATASETS, "data", where),
        protocol=_known(_require(table, "protocol", where), PROTOCOLS, "protocol", where),
        options=dict(_optional(table, "options", where, dict, {})),
        unreleased=unreleased,
    )


def _parse_row(table: Any, index: int, where: str) -> Row:
    where = f"{where}: rows[{index}]"
    table = _typed(table, "rows", where, dict)
    _no_unknown_keys(table, _ROW_KEYS, where)
    row_id = _require(table, "id", where)
    where = f"{where} ({row_id})"
    data = _optional(table, "data", where, str, None)
    if data is not None:
        _known(data, DATASETS, "data", where)
    runs_table = _optional(table, "runs", where, dict, {})
    runs = {name: _parse_run(name, run, data, where) for name, run in runs_table.items()}
    adapter = _optional(table, "adapter", where, str, None)
    if runs and adapter is not None:
        raise InputError(f"{where}: a row has either 'adapter' (reported numbers only) or 'runs', not both")
    if not runs:
        if adapter is None or not adapter.startswith(REPORTED_PREFIX):
            raise InputError(f"{where}: a row without runs needs adapter = 'reported:<method>'")
        if data is None:
            raise InputError(
                f"{where}: a reported-only row needs 'data' (where the paper's numbers come from)"
            )
    return Row(
        id=row_id,
        label=_require(table, "label", where),
        group=_optional(table, "group", where, str, ""),
        data=data,
        settings=_string_dict(table.get("settings", {}), "settings", where),
        adapter=adapter,
        runs=runs,
    )


def _parse_column(table: Any, index: int, where: str) -> Column:
    where = f"{where}: columns[{index}]"
    table = _typed(table, "columns", where, dict)
    _no_unknown_keys(table, _COLUMN_KEYS, where)
    metric = _known_metric(_require(table, "metric", where), where)
    header = _require(table, "header", where)
    data = _optional(table, "data", where, str, None)
    if data is not None:
        _known(data, DATASETS, "data", where)
    decimals = _optional(table, "decimals", where, int, None)
    if decimals is not None and not 0 <= decimals <= 6:
        raise InputError(f"{where}: decimals {decimals} outside 0-6")
    return Column(
        id=_optional(table, "id", where, str, metric),
        metric=metric,
        header=header,
        header_tex=_optional(table, "header_tex", where, str, ""),
        run=_optional(table, "run", where, str, None),
        data=data,
        header_group=_optional(table, "header_group", where, str, ""),
        decimals=decimals,
        delta=_optional(table, "delta", where, bool, True),
        bold=_optional(table, "bold", where, bool, True),
    )


def _parse_setting(table: Any, index: int, where: str) -> SettingColumn:
    where = f"{where}: settings[{index}]"
    table = _typed(table, "settings", where, dict)
    _no_unknown_keys(table, _SETTING_KEYS, where)
    return SettingColumn(
        key=_require(table, "key", where),
        header=_require(table, "header", where),
        header_tex=_optional(table, "header_tex", where, str, ""),
    )


def _unique(items, what: str, where: str) -> None:
    seen = set()
    for item in items:
        if item in seen:
            raise InputError(f"{where}: duplicate {what} {item!r}")
        seen.add(item)


def parse_experiment(data: dict, path: str) -> Experiment:
    """Build and check an :class:`Experiment` from parsed TOML; ``path`` names the file in messages."""
    _no_unknown_keys(data, _TOP_KEYS, path)
    experiment_id = _require(data, "id", path)
    stem = Path(path).stem
    if stem != experiment_id and Path(path).suffix == ".toml":
        raise InputError(f"{path}: id {experiment_id!r} differs from the file name {stem!r}")
    bold = _optional(data, "bold", path, str, "table")
    if bold not in BOLD_SCOPES:
        raise InputError(f"{path}: bold {bold!r} is not one of {', '.join(BOLD_SCOPES)}")
    settings = tuple(
        _parse_setting(t, i, path) for i, t in enumerate(_optional(data, "settings", path, list, []))
    )
    columns = tuple(_parse_column(t, i, path) for i, t in enumerate(_require(data, "columns", path, list)))
    rows = tuple(_parse_row(t, i, path) for i, t in enumerate(_require(data, "rows", path, list)))
    if not columns or not rows:
        raise InputError(f"{path}: needs at least one column and one row")
    _unique((c.id for c in columns), "column id", path)
    _unique((r.id for r in rows), "row id", path)
    _unique((s.key for s in settings), "setting key", path)
    experiment = Experiment(
        id=experiment_id,
        title=_require(data, "title", path),
        paper_label=_require(data, "paper_label", path),
        bold=bold,
        group_header=_optional(data, "group_header", path, str, ""),
        group_labels=_string_dict(data.get("group_labels", {}), "group_labels", path),
        settings=settings,
        columns=columns,
        rows=rows,
        path=path,
    )
    _check_cells(experiment)
    return experiment


def _check_cells(experiment: Experiment) -> None:
    """Every run a column names exists somewhere, and multi-run rows say which run each column uses."""
    run_names = {name for row in experiment.rows for name in row.runs}
    for column in experiment.columns:
        if column.run is not None and column.run not in run_names:
            raise InputError(
                f"{experiment.path}: column {column.id!r} names run {column.run!r}, which no row has"
            )
    for row in experiment.rows:
        for setting in experiment.settings:
            if setting.key not in row.settings:
                raise InputError(f"{experiment.path}: row {row.id!r} has no setting {setting.key!r}")
        for column in experiment.columns:
            if column.run is None and len(row.runs) > 1:
                raise InputError(
                    f"{experiment.path}: row {row.id!r} has runs {sorted(row.runs)}; column {column.id!r} must name its 'run'"
                )
            run = experiment.run_for(row, column)
            if run is not None and column.data is not None and run.data != column.data:
                raise InputError(
                    f"{experiment.path}: row {row.id!r} column {column.id!r}: run data {run.data!r} "
                    f"differs from the column's data {column.data!r}"
                )


def load_experiment_file(path: str | Path) -> Experiment:
    """Load and check one experiment file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise InputError(f"{path}: cannot read ({error.strerror or error})") from None
    except UnicodeDecodeError as error:  # TOML files are UTF-8 by definition
        raise InputError(
            f"{path}: not UTF-8 text (byte 0x{error.object[error.start]:02x} at offset {error.start}); "
            "TOML files must be UTF-8"
        ) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise InputError(f"{path}: not valid TOML ({error})") from None
    return parse_experiment(data, str(path))


def builtin_ids() -> list[str]:
    """The ids of the experiment files shipped in this folder, in the paper's order."""
    stems = [
        p.name[: -len(".toml")] for p in resources.files(__package__).iterdir() if p.name.endswith(".toml")
    ]
    order = {table: index for index, table in enumerate(TABLES)}
    return sorted(stems, key=lambda stem: (order.get(stem, len(order)), stem))


def load_experiment(name: str) -> Experiment:
    """A shipped experiment by id (``table4``, ``supp_grid``), paper number (``4``; ``8``, ``9`` for the
    supplementary tables) or an experiment file path."""
    candidate = TABLE_NUMBERS.get(name, name)
    if candidate in builtin_ids():
        resource = resources.files(__package__).joinpath(f"{candidate}.toml")
        with resources.as_file(resource) as path:
            experiment = load_experiment_file(path)
        return experiment
    if name.endswith(".toml") or Path(name).exists():
        return load_experiment_file(name)
    raise InputError(
        f"unknown experiment {name!r} (shipped: {', '.join(builtin_ids())}; or give a .toml path)"
    )


def load_all() -> list[Experiment]:
    """Every shipped experiment, in the paper's order."""
    return [load_experiment(name) for name in builtin_ids()]
