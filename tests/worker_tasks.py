"""Tasks for the worker-pool tests (tests/metrics/parallel/test_processes_reliability.py), in a module with light imports:
each fork-server worker imports it to unpickle its task."""

from __future__ import annotations

import os
import signal

from monosf.metrics.errors import InputError


class UnpicklableError(Exception):
    def __init__(self, message: str) -> None:
        super().__init__(message)
        self.callback = lambda: None  # makes the exception unpicklable


def task(kind: str, item: int) -> object:
    """``item ** 2``, except for item 3, where it fails in the way ``kind`` names."""
    if item == 3:
        if kind == "input":
            raise InputError(f"frame {item}: damaged")
        if kind == "unpicklable":
            raise UnpicklableError(f"frame {item}: odd state")
        if kind == "killed":
            os.kill(os.getpid(), signal.SIGKILL)
        if kind == "unpicklable-result":
            return lambda: None
    return item * item
