"""The ``monosf`` command line: a thin layer over the library (one module per sub-command in ``commands/``)."""

from monosf.bench.cli.main import build_parser, main

__all__ = ["build_parser", "main"]
