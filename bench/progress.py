"""A minimal progress bar on stderr, drawn only when stderr is a terminal."""

from __future__ import annotations

import sys
import time
from collections.abc import Iterable, Iterator
from typing import TypeVar

T = TypeVar("T")


class ProgressBar:
    """``label [#####     ] 12/200 3.1 it/s``; call :meth:`update` per finished item, :meth:`close` at the end."""

    def __init__(self, total: int | None, label: str = "", stream=None) -> None:
        self.total = total
        self.label = label
        self.stream = stream or sys.stderr
        self.show = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.done = 0
        self.start = time.perf_counter()
        self._last_draw = 0.0

    def _draw(self, final: bool = False) -> None:
        elapsed = time.perf_counter() - self.start
        rate = self.done / elapsed if elapsed > 0 else 0.0
        if self.total:
            filled = int(30 * self.done / self.total)
            text = f"\r{self.label} [{'#' * filled}{' ' * (30 - filled)}] {self.done}/{self.total} {rate:.1f} it/s"
        else:
            text = f"\r{self.label} {self.done} {rate:.1f} it/s"
        self.stream.write(text + ("\n" if final else ""))
        self.stream.flush()

    def update(self, count: int = 1) -> None:
        self.done += count
        now = time.perf_counter()
        if self.show and (now - self._last_draw > 0.1 or self.done == self.total):
            self._draw()
            self._last_draw = now

    def close(self) -> None:
        if self.show:
            self._draw(final=True)


def progress(items: Iterable[T], total: int | None = None, label: str = "", stream=None) -> Iterator[T]:
    """Yield ``items`` while drawing a :class:`ProgressBar`."""
    if total is None:
        try:
            total = len(items)  # type: ignore[arg-type]
        except TypeError:
            total = None
    bar = ProgressBar(total, label, stream)
    for item in items:
        yield item
        bar.update()
    bar.close()
