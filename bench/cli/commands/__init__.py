"""One module per ``monosf`` sub-command.

Each module defines ``NAME``, ``HELP``, ``add_arguments(parser)`` and ``run(args) -> int``, and keeps
heavy imports (torch, pandas) inside ``run`` so that ``monosf --help`` and ``monosf score`` start fast.
"""
