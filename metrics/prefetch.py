"""Running a producer (file reading, decompression, hashing) on a background thread ahead of its consumer.

zlib, hashlib, file reads and large numpy operations release the GIL, so reading frame i + 1 overlaps
scoring frame i on a second core. Order is preserved; an exception in the producer is re-raised in the
consumer at the item where it happened.
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Iterable, Iterator
from typing import TypeVar

T = TypeVar("T")
_DONE = object()


class _Failure:
    def __init__(self, error: BaseException) -> None:
        self.error = error


def prefetch(items: Iterable[T], depth: int = 4) -> Iterator[T]:
    """Yield ``items`` in order while a daemon thread produces up to ``depth`` of them in advance.

    Closing the stream (or leaving it by an exception) stops the producer and waits for it to finish
    the item in hand: a thread still inside native code (zlib, OpenCV) when the interpreter exits is
    what aborts a process with "terminate called without an active exception".
    """
    buffer: queue.Queue = queue.Queue(maxsize=depth)
    stop = threading.Event()

    def offer(item) -> bool:
        while not stop.is_set():
            try:
                buffer.put(item, timeout=0.1)
                return True
            except queue.Full:
                continue
        return False

    def produce() -> None:
        try:
            for item in items:
                if not offer(item):
                    return
            offer(_DONE)
        except BaseException as error:  # handed to the consumer, which re-raises it
            offer(_Failure(error))
        finally:
            close = getattr(items, "close", None)
            if close is not None:  # a generator holding open files: release them in this thread
                close()

    worker = threading.Thread(target=produce, daemon=True, name="prefetch")
    worker.start()
    try:
        while True:
            item = buffer.get()
            if item is _DONE:
                return
            if isinstance(item, _Failure):
                raise item.error
            yield item
    finally:
        stop.set()
        worker.join()
