"""The one exception type that means "the user's input is wrong" (the CLI turns it into exit code 2)."""

from __future__ import annotations

import zipfile
import zlib


class InputError(ValueError):
    """A bad input file or argument. The message is one line naming the file and what is wrong."""

    def __init__(self, message: str) -> None:
        super().__init__(" ".join(str(message).split()))


# What numpy and zipfile raise for a truncated or damaged ``.npz`` / ``.zip`` (bad CRC-32, broken deflate
# stream, short member, unsupported or encrypted member): readers catch these and raise InputError.
ARCHIVE_ERRORS: tuple[type[BaseException], ...] = (
    OSError,
    ValueError,
    EOFError,
    zipfile.BadZipFile,
    zlib.error,
    NotImplementedError,
    RuntimeError,
)
