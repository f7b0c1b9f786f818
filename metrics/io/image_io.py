"""The one way the suite decodes an image with OpenCV: no libpng or OpenCV line on stderr, one InputError.

OpenCV's PNG decoder is libpng, which prints ``libpng error: ...`` / ``libpng warning: ...`` on stderr from C
when a file is damaged, and OpenCV logs its own ``[ WARN:...]`` lines; the user should see only the suite's
one-line error. Two paths keep them quiet:

* an *ordinary* PNG (see :mod:`monosf.metrics.io.png_fast`: checked chunk by chunk and inflated in Python, exactly as
  libpng would) is handed to OpenCV re-wrapped with its checked scanlines, a file libpng reads without a
  word, so it decodes on any thread at full speed (this is every PNG a normal writer produces);
* anything else (damaged, truncated or unusual files, other formats) is decoded with file descriptor 2
  redirected to a temporary file. The redirection is process-wide, so those decodes are serialised under
  one lock; what other threads write to stderr meanwhile is passed on afterwards, only the decoder's own
  lines are dropped, and the first of them becomes the reason in the error message. ``fork`` waits for the
  lock, so a child never starts with stderr redirected.

OpenCV alone decides what the second kind of file holds or why it is refused, so the suite accepts exactly
the files ``cv2.imread`` accepts, with the same pixels. A chunk claiming more bytes than the file holds,
or a header claiming more pixels than it can hold, is refused before OpenCV allocates what they declare
(:func:`monosf.metrics.io.png_fast.refusal`); every error is an :class:`~monosf.metrics.errors.InputError` (picklable, so it
crosses from scoring worker processes unchanged).
"""

from __future__ import annotations

import os
import re
import sys
import tempfile
import threading
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

import cv2
import numpy as np
from monosf.metrics.errors import InputError
from monosf.metrics.io import png_fast

T = TypeVar("T")
PathLike = str | os.PathLike

_GUARD = threading.Lock()  # held while file descriptor 2 is redirected
if hasattr(os, "register_at_fork"):
    os.register_at_fork(before=_GUARD.acquire, after_in_parent=_GUARD.release, after_in_child=_GUARD.release)

_LIBPNG = re.compile(rb"^libpng (?:error|warning): ?(.*)$")
# "[ WARN:0@0.012] global grfmt_png.cpp:792 readFromStreamOrBuffer PNG input buffer is incomplete"
_OPENCV = (
    re.compile(rb"^\[ ?(?:FATAL|ERROR|WARN|INFO|DEBUG|VERBOSE):[^\]]*\] (?:\S+ ){0,3}?\S+:\d+ \S+ (.*)$"),
    re.compile(rb"^\[ ?(?:FATAL|ERROR|WARN|INFO|DEBUG|VERBOSE):[^\]]*\] (.*)$"),  # any other OpenCV log line
)
_CV_LOCATION = re.compile(r"OpenCV\([^)]*\) \S+:\d+: error: ")
_MAX_REASONS = 3
_UNSET: object = object()


def _write_all(fd: int, data: bytes) -> None:
    while data:
        data = data[os.write(fd, data) :]


def quietly(call: Callable[[], T]) -> tuple[T | None, BaseException | None, list[str]]:
    """Run ``call()`` with stderr captured: (its result or None, the exception it raised or None, the
    decoder messages it printed, as "libpng: ..." / "OpenCV: ...").

    Lines that are not libpng's or OpenCV's (another thread's output) are written to stderr afterwards.
    """
    result = error = None
    with _GUARD:
        try:
            saved = os.dup(2)
        except OSError:  # no stderr at all: nothing to keep quiet
            saved = None
        if saved is None:
            try:
                result = call()
            except Exception as raised:  # handed to the caller with the messages
                error = raised
            return result, error, []
        try:
            with tempfile.TemporaryFile() as sink:
                try:
                    sys.stderr.flush()
                except (AttributeError, OSError, ValueError):
                    pass
                os.dup2(sink.fileno(), 2)
                try:
                    result = call()
                except Exception as raised:
                    error = raised
                finally:
                    os.dup2(saved, 2)
                sink.seek(0)
                captured = sink.read()
        finally:
            os.close(saved)
    reasons: list[str] = []
    passed_on: list[bytes] = []
    after_decoder_line = False
    for line in captured.splitlines(keepends=True):
        text = line.rstrip(b"\r\n")
        if match := _LIBPNG.match(text):
            reasons.append("libpng: " + _tidy(match.group(1)))
        elif match := (_OPENCV[0].match(text) or _OPENCV[1].match(text)):
            reasons.append("OpenCV: " + _tidy(match.group(1)))
        elif not (after_decoder_line and not text.strip()):  # an OpenCV message ends with an empty line
            passed_on.append(line)
            after_decoder_line = False
            continue
        after_decoder_line = True
    if passed_on:
        try:
            _write_all(2, b"".join(passed_on))
        except OSError:
            pass
    return result, error, reasons


def _tidy(message: bytes | str) -> str:
    """A decoder message without OpenCV's "OpenCV(5.1.0) /path/file.cpp:80: error: " location prefixes."""
    text = message.decode("utf-8", "replace") if isinstance(message, bytes) else message
    return " ".join(_CV_LOCATION.sub("", text).split())


def _reason(messages: list[str], error: BaseException | None, fallback: str) -> str:
    """One line from the decoder's messages: "libpng: A; B" (the first few, the source named once)."""
    if error is not None:
        messages = [*messages, "OpenCV: " + (_tidy(str(error)) or type(error).__name__)]
    parts, source = [], None
    for message in dict.fromkeys(messages):  # distinct, in order
        origin, text = message.split(": ", 1)
        parts.append(text if origin == source else message)
        source = origin
        if len(parts) == _MAX_REASONS:
            break
    return "; ".join(parts) if parts else fallback


def _imdecode(data: bytes | bytearray | memoryview, flags: int) -> np.ndarray | None:
    return cv2.imdecode(np.frombuffer(data, dtype=np.uint8), flags)


def decode(
    data: bytes,
    flags: int,
    label: str,
    what: str = "image",
    scanlines: png_fast.Scanlines | None | object = _UNSET,
) -> np.ndarray:
    """``cv2.imdecode(data, flags)``, or an InputError "<label>: not a readable <what> (corrupt or truncated;
    <the decoder's reason>)".

    ``scanlines``: :func:`monosf.metrics.io.png_fast.inflate` of ``data`` when the caller already has it (None: not
    an ordinary PNG).
    """
    if not data:
        raise InputError(f"{label}: empty file")
    is_png = bytes(data[:8]) == png_fast.SIGNATURE
    if is_png:
        if (certain := png_fast.refusal(data)) is not None:
            raise InputError(f"{label}: not a readable PNG (corrupt or truncated; {certain})")
        if scanlines is _UNSET:
            scanlines = png_fast.inflate(data)
        if isinstance(scanlines, png_fast.Scanlines):
            try:
                image = _imdecode(png_fast.stored_png(scanlines), flags)
            except (
                cv2.error
            ) as error:  # OpenCV's own limits (OPENCV_IO_MAX_IMAGE_PIXELS): raised, not printed
                raise InputError(f"{label}: not a readable PNG ({_reason([], error, '')})") from None
            if image is None:  # cannot happen for a checked file; said plainly if it ever does
                raise InputError(f"{label}: not a readable PNG (OpenCV refused a checked file)")
            return image
    image, error, messages = quietly(lambda: _imdecode(data, flags))
    if image is None:
        kind = "PNG" if is_png else what
        fallback = png_fast.diagnose(data) if is_png or what == "PNG" else "unknown format"
        raise InputError(
            f"{label}: not a readable {kind} (corrupt or truncated; {_reason(messages, error, fallback)})"
        )
    return image


def read_bytes(path: PathLike, label: str | None = None) -> bytes:
    """A file's contents, or an InputError naming it (missing, unreadable, empty)."""
    path = Path(path)
    label = label or str(path)
    if not path.is_file():
        raise InputError(f"{label}: file not found")
    try:
        data = path.read_bytes()
    except OSError as error:
        raise InputError(f"{label}: cannot read ({error.strerror or error})") from None
    if not data:
        raise InputError(f"{label}: empty file")
    return data


def read(path: PathLike, flags: int, what: str = "image") -> np.ndarray:
    """``cv2.imread(path, flags)`` without a word from the decoder, or an InputError naming the file."""
    return decode(read_bytes(path), flags, str(path), what)


def read_rgb(path: PathLike) -> np.ndarray:
    """An image file as 8-bit H x W x 3 RGB (``cv2.IMREAD_COLOR``, channels reversed)."""
    return cv2.cvtColor(read(path, cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
