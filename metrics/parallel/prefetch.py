"""Running a producer (file reading, decompression, hashing) on a background thread ahead of its consumer.

zlib, hashlib, file reads and large numpy operations release the GIL, so reading frame i + 1 overlaps
scoring frame i on a second core. Order is preserved; an exception in the producer is re-raised in the
consumer at the item where it happened.

The thread never outlives the stream: closing it (``close()``, leaving a ``with`` block, the end of the items,
an error in the consumer, ``KeyboardInterrupt``) stops the producer after the item it is working on and joins
it. A thread left running at interpreter exit would be stopped inside native code (OpenCV's PNG decoder,
zlib), which aborts the process ("terminate called without an active exception", exit 134).
"""

from __future__ import annotations

import contextlib
import queue
import threading
from collections.abc import Iterable
from typing import Generic, TypeVar

T = TypeVar("T")
_DONE = object()
_POLL_SECONDS = 0.05


class _Failure:
    def __init__(self, error: BaseException) -> None:
        self.error = error


def _put(buffer: queue.Queue, stop: threading.Event, item: object) -> bool:
    """Hand ``item`` to the consumer; False when the consumer closed the stream meanwhile."""
    while not stop.is_set():
        try:
            buffer.put(item, timeout=_POLL_SECONDS)
            return True
        except queue.Full:
            continue
    return False


def _produce(items: Iterable, buffer: queue.Queue, stop: threading.Event) -> None:
    """The thread's body. It holds no reference to the :class:`Prefetch`, so an abandoned stream is collected
    and its ``__del__`` stops the thread."""
    iterator = iter(items)
    try:
        for item in iterator:
            if not _put(buffer, stop, item):
                return
        _put(buffer, stop, _DONE)
    except BaseException as error:  # handed to the consumer, which re-raises it
        _put(buffer, stop, _Failure(error))
    finally:
        close = getattr(iterator, "close", None)
        if close is not None:  # a generator's own cleanup (open files) runs here, in its thread
            with contextlib.suppress(Exception):  # the stream is over: its cleanup error has no consumer
                close()


class Prefetch(Generic[T]):
    """An iterator over ``items`` produced by a thread up to ``depth`` items ahead (see :func:`prefetch`)."""

    def __init__(self, items: Iterable[T], depth: int = 4) -> None:
        self._buffer: queue.Queue = queue.Queue(maxsize=depth)
        self._stop = threading.Event()
        self._finished = False
        self._thread = threading.Thread(
            target=_produce, args=(items, self._buffer, self._stop), daemon=True, name="prefetch"
        )
        self._thread.start()

    def __iter__(self) -> Prefetch[T]:
        return self

    def __next__(self) -> T:
        if self._finished:
            raise StopIteration
        try:
            item = self._buffer.get()
        except BaseException:  # KeyboardInterrupt while waiting
            self.close()
            raise
        if item is _DONE:
            self.close()
            raise StopIteration
        if isinstance(item, _Failure):
            self.close()
            raise item.error
        return item

    def close(self) -> None:
        """Stop the producer and wait for its thread to end (it finishes the item in hand first)."""
        self._finished = True
        self._stop.set()
        if self._thread is not threading.current_thread():
            self._thread.join()

    def __enter__(self) -> Prefetch[T]:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    def __del__(self) -> None:
        self._stop.set()


def prefetch(items: Iterable[T], depth: int = 4) -> Prefetch[T]:
    """Yield ``items`` in order while a daemon thread produces up to ``depth`` of them in advance.

    Close the stream (or use it as a context manager) when stopping before its end: that joins the thread.
    """
    return Prefetch(items, depth)
