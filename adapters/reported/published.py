"""The published-results registry: every number in the tables of Hur & Roth, CVPR 2020 (main paper
Tables 1-7 and the supplementary hyper-parameter grid and decoder-splitting tables).

``published.csv`` (next to this module) has one line per table cell that holds a number:

* ``table``: ``table1`` ... ``table7``, ``supp_grid``, ``supp_decoder_split`` (the experiment ids of
  ``bench/experiments/``);
* ``row``: the row id, unique within the table; ``method``: the model the number belongs to;
* ``metric``: the suite's metric name (result-JSON convention: ``D1-all``, ``Fl-all``, ``SF-all``, ``Fl-epe``,
  ``abs_rel`` ... ``a3``, ``runtime``); ``value`` and ``unit`` (``%``, ``px``, ``m``, ``ratio``, ``s``);
* ``source``: the paper's ``\\cite`` key for the method, or ``ours`` for models Hur & Roth trained;
* ``dataset``: what the number was measured on (``kitti-2015-train`` = the 200 KITTI Scene Flow training
  frames, ``kitti-2015-test`` = the benchmark server, ``kitti-eigen-test`` = the 697 Eigen test frames);
* ``group``: the table section (e.g. ``eigen-split``, ``stereo``); ``settings``: ``key=value;...`` for
  the setting columns of ablation tables (augmentation, CAM-Convs, loss terms, loss weights);
* ``flags``: ``;``-separated markers: ``bold`` (bold in the paper), ``parenthesised`` (printed in
  parentheses), ``lower-bound`` (printed as "(> x)"), ``trained-on-eval-set`` (Table 4's fine-tuned
  model, trained on the frames it is scored on), ``stereo-training`` (the paper's § mark),
  ``gt-scaled`` (predictions scaled with ground truth at test time, stated in Sec. 4.4 of the text),
  ``repeats=<row>`` (the supplementary grid prints some configurations twice).

Cells printed as "--" have no line. Nothing here is computed: it is a transcription, checked cell by
cell against the paper's LaTeX by the tests.
"""

from __future__ import annotations

import csv
import functools
import re
from dataclasses import dataclass
from importlib import resources

from monosf.metrics.errors import InputError

CSV_NAME = "published.csv"
COLUMNS = (
    "table",
    "row",
    "method",
    "metric",
    "value",
    "unit",
    "source",
    "dataset",
    "group",
    "settings",
    "flags",
)
TABLES = (
    "table1",
    "table2",
    "table3",
    "table4",
    "table5",
    "table6",
    "table7",
    "supp_grid",
    "supp_decoder_split",
)
KNOWN_FLAGS = ("bold", "parenthesised", "lower-bound", "trained-on-eval-set", "stereo-training", "gt-scaled")
OURS = "ours"


@dataclass(frozen=True)
class PublishedValue:
    """One number of one table cell, as the paper prints it."""

    table: str
    row: str
    method: str
    metric: str
    value: float
    printed: str  # the number as the paper prints it ("46.50", "100"), without markers
    unit: str
    source: str
    dataset: str
    group: str
    settings: tuple[tuple[str, str], ...]
    flags: tuple[str, ...]

    @property
    def parenthesised(self) -> bool:
        return "parenthesised" in self.flags

    @property
    def lower_bound(self) -> bool:
        return "lower-bound" in self.flags

    @property
    def comparable(self) -> bool:
        """False for numbers the paper itself sets apart: bounds and results on training data."""
        return not (self.parenthesised or self.lower_bound or "trained-on-eval-set" in self.flags)

    @property
    def repeats(self) -> str | None:
        for flag in self.flags:
            if flag.startswith("repeats="):
                return flag.split("=", 1)[1]
        return None

    def cell_key(self) -> tuple[str, str, str, str]:
        """What identifies the cell: (table, row, metric, dataset)."""
        return (self.table, self.row, self.metric, self.dataset)

    def as_dict(self) -> dict[str, object]:
        return {
            "table": self.table,
            "row": self.row,
            "method": self.method,
            "metric": self.metric,
            "value": self.value,
            "printed": self.printed,
            "unit": self.unit,
            "source": self.source,
            "dataset": self.dataset,
            "group": self.group,
            "settings": dict(self.settings),
            "flags": list(self.flags),
        }


def method_slug(method: str) -> str:
    """The adapter-name form of a method name: lower case, ``++`` -> ``-pp``, ``+`` -> ``-plus-``, other
    runs of non-alphanumerics -> ``-`` (``"EPC++"`` -> ``"epc-pp"``, ``"Liu et al."`` -> ``"liu-et-al"``)."""
    text = method.lower().replace("++", "-pp").replace("+", "-plus-")
    return re.sub(r"[^a-z0-9]+", "-", text).strip("-")


def _parse_settings(text: str, where: str) -> tuple[tuple[str, str], ...]:
    if not text:
        return ()
    pairs = []
    for item in text.split(";"):
        key, sep, value = item.partition("=")
        if not sep or not key or not value:
            raise InputError(f"{where}: settings item {item!r} is not key=value")
        pairs.append((key, value))
    return tuple(pairs)


def _parse_flags(text: str, where: str) -> tuple[str, ...]:
    flags = tuple(flag for flag in text.split(";") if flag)
    for flag in flags:
        if flag not in KNOWN_FLAGS and not flag.startswith("repeats="):
            raise InputError(
                f"{where}: unknown flag {flag!r} (known: {', '.join(KNOWN_FLAGS)}, repeats=<row>)"
            )
    return flags


def parse_published(text: str, name: str = CSV_NAME) -> list[PublishedValue]:
    """Parse registry CSV text; every line is checked (header, table id, number, flags, duplicates)."""
    reader = csv.DictReader(text.splitlines())
    if tuple(reader.fieldnames or ()) != COLUMNS:
        raise InputError(f"{name}: header {reader.fieldnames} is not {list(COLUMNS)}")
    values: list[PublishedValue] = []
    seen: set[tuple[str, str, str, str]] = set()
    for line_number, record in enumerate(reader, start=2):
        where = f"{name}:{line_number}"
        if None in record.values() or None in record:
            raise InputError(f"{where}: expected {len(COLUMNS)} fields")
        if record["table"] not in TABLES:
            raise InputError(f"{where}: unknown table {record['table']!r}")
        for required in ("row", "method", "metric", "value", "source", "dataset"):
            if not record[required]:
                raise InputError(f"{where}: empty {required!r}")
        try:
            number = float(record["value"])
        except ValueError:
            raise InputError(f"{where}: value {record['value']!r} is not a number") from None
        value = PublishedValue(
            table=record["table"],
            row=record["row"],
            method=record["method"],
            metric=record["metric"],
            value=number,
            printed=record["value"],
            unit=record["unit"],
            source=record["source"],
            dataset=record["dataset"],
            group=record["group"],
            settings=_parse_settings(record["settings"], where),
            flags=_parse_flags(record["flags"], where),
        )
        if value.cell_key() in seen:
            raise InputError(f"{where}: duplicate cell {value.cell_key()}")
        seen.add(value.cell_key())
        values.append(value)
    return values


@functools.cache
def load_published() -> tuple[PublishedValue, ...]:
    """The registry shipped with the package (read once per process)."""
    text = resources.files(__package__).joinpath(CSV_NAME).read_text(encoding="utf-8")
    return tuple(parse_published(text, CSV_NAME))


# The supplementary tables continue the paper's numbering.
TABLE_NUMBERS = {str(n): f"table{n}" for n in range(1, 8)} | {"8": "supp_grid", "9": "supp_decoder_split"}


def normalise_table_id(table: str) -> str:
    """``"4"`` or ``"table4"`` -> ``"table4"``, ``"8"`` -> ``"supp_grid"``, ``"9"`` -> ``"supp_decoder_split"``;
    unknown ids raise InputError."""
    candidate = TABLE_NUMBERS.get(table, table)
    if candidate not in TABLES:
        raise InputError(f"unknown table {table!r} (known: 1-9, {', '.join(TABLES)})")
    return candidate


def published_values(table: str | None = None, method: str | None = None) -> list[PublishedValue]:
    """Registry lines, optionally of one table (id or number) and/or one method slug."""
    values = list(load_published())
    if table is not None:
        wanted = normalise_table_id(table)
        values = [value for value in values if value.table == wanted]
    if method is not None:
        values = [value for value in values if method_slug(value.method) == method]
    return values


def published_for(*, method: str, checkpoint: str | None = None) -> list[PublishedValue]:
    """What a ``reported:<slug>`` adapter stands for: that method's published numbers. It is the specs'
    factory in name only (``registry.create`` refuses kind "reported"); ``checkpoint`` is accepted and
    ignored to keep the factory signature."""
    values = published_values(method=method)
    if not values:
        raise InputError(f"no published numbers for method {method!r}")
    return values
