"""The background producer keeps order and hands producer errors to the consumer."""

from __future__ import annotations

import threading

import pytest
from monosf.metrics.parallel.prefetch import prefetch


def test_order_and_producer_thread():
    threads = []

    def produce():
        for i in range(50):
            threads.append(threading.current_thread().name)
            yield i

    assert list(prefetch(produce(), depth=3)) == list(range(50))
    assert set(threads) == {"prefetch"}


def test_producer_error_surfaces_at_its_item():
    def produce():
        yield 1
        yield 2
        raise OSError("disk gone")

    seen = []
    with pytest.raises(OSError, match="disk gone"):
        for item in prefetch(produce()):
            seen.append(item)
    assert seen == [1, 2]


def test_consumer_stopping_early_releases_the_producer():
    produced = []

    def produce():
        for i in range(1000):
            produced.append(i)
            yield i

    stream = prefetch(produce(), depth=2)
    assert next(stream) == 0
    workers = [t for t in threading.enumerate() if t.name == "prefetch" and t.is_alive()]
    assert workers
    stream.close()
    for worker in workers:
        worker.join(timeout=2)  # without the stop signal it would block on the full queue forever
    assert not any(worker.is_alive() for worker in workers)
    assert len(produced) < 10
