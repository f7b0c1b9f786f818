"""The one exception type that means "the user's input is wrong" (the CLI turns it into exit code 2)."""

from __future__ import annotations


class InputError(ValueError):
    """A bad input file or argument. The message is one line naming the file and what is wrong."""

    def __init__(self, message: str) -> None:
        super().__init__(" ".join(str(message).split()))
