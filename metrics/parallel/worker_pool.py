"""Worker processes for scoring: results in input order, worker errors re-raised in the parent, no orphans.

:class:`WorkerPool` replaces ``concurrent.futures.ProcessPoolExecutor`` for the scorers because the executor
leaves three things to chance that a benchmark run in CI cannot:

* **The parent dies** (OOM killer, CI timeout, SIGKILL). Executor workers wait on a queue whose write end they
  hold themselves, so they sleep forever, and with them the fork server and resource tracker, all holding the
  caller's stdout/stderr (a CI step waiting for end of output hangs). Here every worker watches a *lifeline*
  pipe whose only write end is in the parent: end of file means the parent is gone and the worker exits at
  once. On Linux ``PR_SET_PDEATHSIG`` also kills a forked worker with its parent, even while it is busy in
  native code. Once the workers are gone the fork server and resource tracker see their pipes close and exit.
* **Ctrl-C.** A terminal sends SIGINT to every process of the foreground group; executor workers print a
  ``KeyboardInterrupt`` traceback each. Workers here ignore SIGINT (the parent handles it and terminates them);
  it is blocked while they start, so a Ctrl-C at that moment cannot hit a half-started worker either.
* **Errors.** The executor pickles a worker's exception and fails with ``PicklingError`` (or hangs) when it
  cannot. Here an exception is sent back only if it survives a pickle round trip, else as its type name,
  message and traceback; an :class:`~monosf.metrics.errors.InputError` is re-raised as itself (one line for the CLI),
  anything else as itself or as a :class:`WorkerError`, with the worker's traceback as its cause. A worker that
  dies (killed, crashed) is reported as a :class:`WorkerError`, never waited for.

Each worker has its own pipe to the parent, so one dying mid-message cannot corrupt another's results.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import pickle
import signal
import sys
import threading
import traceback
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from typing import Any

from monosf.metrics.errors import InputError

_IN_FLIGHT = 2  # tasks queued per worker, so that it never waits for the parent between two tasks
_ORPHANED_EXIT = 70  # exit status of a worker whose parent died
_JOIN_SECONDS = 5.0


class WorkerError(RuntimeError):
    """A worker process failed in a way that is not an :class:`InputError` (a bug, a crash, a kill)."""


class _RemoteTraceback(Exception):
    """Carries a worker's formatted traceback as the ``__cause__`` of the error re-raised in the parent."""

    def __init__(self, text: str) -> None:
        super().__init__(text)
        self.text = text

    def __str__(self) -> str:
        return f'\n"""\n{self.text}"""'


@dataclass(frozen=True)
class _Failure:
    """An exception raised in a worker, in a form that always pickles."""

    pickled: bytes | None  # the exception itself, when it survived a pickle round trip
    type_name: str
    message: str
    traceback: str

    @classmethod
    def of(cls, error: BaseException) -> _Failure:
        text = "".join(traceback.format_exception(type(error), error, error.__traceback__))
        try:
            pickled: bytes | None = pickle.dumps(error)
            pickle.loads(pickled)
        except Exception:  # unpicklable class (e.g. an extension's error type) or state
            pickled = None
        name = f"{type(error).__module__}.{type(error).__qualname__}"
        return cls(pickled, name, str(error), text)

    def exception(self) -> BaseException:
        """The error to raise in the parent (its ``__cause__`` holds the worker's traceback)."""
        error: BaseException | None = None
        if self.pickled is not None:
            with contextlib.suppress(Exception):
                error = pickle.loads(self.pickled)
        if isinstance(error, InputError):
            error.__cause__ = None
            error.__suppress_context__ = True
            return error
        if error is None:
            error = WorkerError(f"{self.type_name}: {self.message}" if self.message else self.type_name)
        error.__cause__ = _RemoteTraceback(self.traceback)
        return error


def _set_parent_death_signal() -> None:
    """Linux: have the kernel SIGKILL this process when its parent exits (``prctl(PR_SET_PDEATHSIG)``)."""
    if not sys.platform.startswith("linux"):
        return
    import ctypes

    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)  # 1 = PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def _watch_lifeline(lifeline: Connection) -> None:
    """Exit the process as soon as the parent's end of the lifeline closes (the parent exited or died)."""

    def watch() -> None:
        with contextlib.suppress(EOFError, OSError):
            while True:
                lifeline.recv_bytes()  # the parent never writes: this returns only at end of file
        os._exit(_ORPHANED_EXIT)

    threading.Thread(target=watch, name="lifeline", daemon=True).start()


def _detach_from_caller() -> None:
    """Workers read no input and print nothing: do not hold the caller's stdin/stdout open. (stderr stays,
    for the interpreter's own fatal-error messages.)"""
    devnull = os.open(os.devnull, os.O_RDWR)
    for fd in (0, 1):
        with contextlib.suppress(OSError):
            os.dup2(devnull, fd)
    os.close(devnull)


def _worker_main(
    conn: Connection,
    lifeline: Connection,
    lifeline_parent_end: Connection,
    task: Callable[[Any], Any],
    initializer: Callable[[], None] | None,
) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    if hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})  # blocked by the parent during start
    _set_parent_death_signal()
    lifeline_parent_end.close()  # a forked (or fd-passed) copy; only the parent's must keep the pipe open
    _watch_lifeline(lifeline)
    _detach_from_caller()
    if initializer is not None:
        initializer()
    while True:
        try:
            message = conn.recv()
        except (EOFError, OSError):
            return
        if message is None:
            return
        index, item = message
        try:
            reply = (index, True, task(item))
        except BaseException as error:
            reply = (index, False, _Failure.of(error))
        try:
            conn.send(reply)
        except Exception as error:  # a result that does not pickle: pickling fails before anything is sent
            problem = WorkerError(f"a worker's result cannot be sent back: {type(error).__name__}: {error}")
            conn.send((index, False, _Failure.of(problem)))


def _describe_exit(code: int | None) -> str:
    if code is None:
        return "vanished"
    if code < 0:
        try:
            name = signal.Signals(-code).name
        except ValueError:
            name = f"signal {-code}"
        hint = " (out of memory?)" if -code == signal.SIGKILL else ""
        return f"was killed by {name}{hint}"
    return f"exited with code {code}"


@contextlib.contextmanager
def _sigint_blocked() -> Iterator[None]:
    """Block SIGINT in this thread while children start: they inherit the mask (a fork server started now
    passes it on to its children) and unblock it only once they ignore SIGINT."""
    if not hasattr(signal, "pthread_sigmask"):
        yield
        return
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


class WorkerPool:
    """``workers`` processes applying ``task`` to items; use as a context manager around :meth:`map`.

    Args:
        task: a picklable callable (a module-level function or a ``functools.partial`` of one); it is sent
            to each worker once, at start.
        workers: number of processes.
        context: a ``multiprocessing`` context (fork, forkserver or spawn).
        initializer: called once in each worker before its first task.

    Leaving the ``with`` block normally stops the workers after their last task; leaving it by an exception
    (including ``KeyboardInterrupt``) terminates them at once. Either way every worker has exited when the
    block is left.
    """

    def __init__(
        self,
        task: Callable[[Any], Any],
        workers: int,
        context: multiprocessing.context.BaseContext,
        initializer: Callable[[], None] | None = None,
    ) -> None:
        if workers < 1:
            raise ValueError(f"workers={workers}: need at least 1")
        self._task = task
        self._count = workers
        self._context = context
        self._initializer = initializer
        self._processes: list[multiprocessing.process.BaseProcess] = []
        self._conns: list[Connection] = []
        self._lifeline: Connection | None = None

    def __enter__(self) -> WorkerPool:
        try:
            self._start()
        except BaseException:
            self.terminate()
            raise
        return self

    def __exit__(self, kind, value, tb) -> None:
        if kind is None:
            self.close()
        else:
            self.terminate()

    def _start(self) -> None:
        lifeline, self._lifeline = self._context.Pipe(duplex=False)
        try:
            with _sigint_blocked():
                for _ in range(self._count):
                    parent_end, child_end = self._context.Pipe()
                    process = self._context.Process(
                        target=_worker_main,
                        args=(child_end, lifeline, self._lifeline, self._task, self._initializer),
                        name="monosf-worker",
                        daemon=True,
                    )
                    self._conns.append(parent_end)
                    self._processes.append(process)
                    process.start()
                    child_end.close()
        finally:
            lifeline.close()  # the workers hold the read end now

    def map(self, items: Sequence[Any]) -> Iterator[Any]:
        """Yield ``task(item)`` for every item, in input order, while the workers compute ahead."""
        todo = list(enumerate(items))[::-1]  # popped from the end
        done: dict[int, Any] = {}
        busy: dict[int, list[int]] = {w: [] for w in range(len(self._processes))}
        next_index = 0

        def feed(worker: int) -> None:
            while todo and len(busy[worker]) < _IN_FLIGHT:
                index, item = todo.pop()
                try:
                    self._conns[worker].send((index, item))
                except OSError:  # BrokenPipeError: the worker is gone
                    self._raise_died(worker)
                busy[worker].append(index)

        for worker in busy:
            feed(worker)
        while next_index < len(items):
            if next_index in done:
                yield done.pop(next_index)
                next_index += 1
                continue
            watched = {}
            for worker, pending in busy.items():
                if pending:
                    watched[self._conns[worker]] = worker
                    watched[self._processes[worker].sentinel] = worker
            for ready in wait(list(watched)):
                worker = watched[ready]
                if ready is not self._conns[worker]:
                    if self._conns[worker].poll():
                        continue  # its last results are still in the pipe: read them first
                    self._raise_died(worker)
                try:
                    index, ok, payload = self._conns[worker].recv()
                except (EOFError, OSError):
                    self._raise_died(worker)
                busy[worker].remove(index)
                if not ok:
                    raise payload.exception()
                done[index] = payload
                feed(worker)

    def _raise_died(self, worker: int) -> None:
        process = self._processes[worker]
        process.join(1.0)
        raise WorkerError(f"a worker process (pid {process.pid}) {_describe_exit(process.exitcode)}")

    def close(self) -> None:
        """Let the workers finish and exit; terminate any that does not within a few seconds."""
        for conn in self._conns:
            with contextlib.suppress(OSError):
                conn.send(None)
        for process in self._processes:
            process.join(_JOIN_SECONDS)
        self.terminate()

    def terminate(self) -> None:
        """Stop every worker now (SIGTERM, then SIGKILL) and release the pipes."""
        for process in self._processes:
            if process.is_alive():
                process.terminate()
        for process in self._processes:
            process.join(_JOIN_SECONDS)
            if process.is_alive():
                process.kill()
                process.join()
        for conn in self._conns:
            conn.close()
        if self._lifeline is not None:
            self._lifeline.close()
            self._lifeline = None
        self._processes, self._conns = [], []
