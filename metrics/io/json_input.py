"""Reading a JSON document a user names, with the one-line errors of :class:`monosf.metrics.errors.InputError`."""

from __future__ import annotations

import json
from pathlib import Path

from monosf.metrics.errors import InputError


def read_json(path: str | Path) -> object:
    """The parsed document at ``path``; an unreadable file or invalid JSON is an InputError naming it."""
    path = Path(path)
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except OSError as error:
        raise InputError(f"{path}: cannot read ({error.strerror or error.__class__.__name__})") from None
    except ValueError as error:
        raise InputError(f"{path}: not valid JSON ({error})") from None
