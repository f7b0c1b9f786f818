"""Experiment definitions: the paper's tables as TOML files in this folder, and their schema (:mod:`.schema`)."""

from monosf.bench.experiments.schema import (
    DATASETS,
    PROTOCOLS,
    Column,
    Experiment,
    Row,
    Run,
    builtin_ids,
    load_all,
    load_experiment,
    load_experiment_file,
)

__all__ = [
    "DATASETS",
    "PROTOCOLS",
    "Column",
    "Experiment",
    "Row",
    "Run",
    "builtin_ids",
    "load_all",
    "load_experiment",
    "load_experiment_file",
]
