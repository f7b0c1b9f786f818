"""A minimal progress bar on stderr, shown only when stderr is a terminal."""

from __future__ import annotations

import sys
import time
from collections.abc import Iterable, Iterator
from typing import TypeVar

T = TypeVar("T")


def progress(items: Iterable[T], total: int | None = None, label: str = "", stream=None) -> Iterator[T]:
    """Yield ``items`` while drawing ``label [#####     ] 12/200 3.1 it/s`` on a terminal."""
    stream = stream or sys.stderr
    if total is None:
        try:
            total = len(items)  # type: ignore[arg-type]
        except TypeError:
            total = None
    show = hasattr(stream, "isatty") and stream.isatty()
    start = time.perf_counter()
    last_draw = 0.0
    done = 0

    def draw(final: bool = False) -> None:
        elapsed = time.perf_counter() - start
        rate = done / elapsed if elapsed > 0 else 0.0
        if total:
            filled = int(30 * done / total)
            bar = "#" * filled + " " * (30 - filled)
            text = f"\r{label} [{bar}] {done}/{total} {rate:.1f} it/s"
        else:
            text = f"\r{label} {done} {rate:.1f} it/s"
        stream.write(text + ("\n" if final else ""))
        stream.flush()

    for item in items:
        yield item
        done += 1
        now = time.perf_counter()
        if show and (now - last_draw > 0.1 or done == total):
            draw()
            last_draw = now
    if show:
        draw(final=True)
