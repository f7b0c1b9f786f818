"""Split files naming KITTI raw frames, in the two formats in use.

monodepth2: one frame a line, ``<date>/<drive> <frame> l|r``, e.g.
``2011_09_26/2011_09_26_drive_0002_sync 0000000069 l``.

Self-Mono-SF: image paths relative to the raw root, ``<date>/<drive>/image_0X/data/<frame>.<ext>``, optionally
followed by more paths of the same frame (e.g. the right image); the first path names the frame and
``image_02`` / ``image_03`` its side.

Blank lines are skipped; any other line that fits neither format is an error naming the file and line.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

from monosf.metrics.errors import InputError
from monosf.metrics.io.kitti_raw import RawFrame

_IMAGE_PATH = re.compile(
    r"^(?P<date>[^/]+)/(?P<drive>[^/]+)/image_0(?P<camera>[23])/data/(?P<frame>\d+)\.\w+$"
)
_SIDE_OF_CAMERA = {"2": "l", "3": "r"}


def parse_split_line(line: str) -> RawFrame:
    """The frame one split line names (either format)."""
    tokens = line.split()
    if len(tokens) == 3 and tokens[2] in ("l", "r"):
        folder, frame, side = tokens
        date, sep, drive = folder.partition("/")
        if not sep or "/" in drive or not frame.isdigit():
            raise ValueError("expected <date>/<drive> <frame> l|r")
        return RawFrame(date, drive, int(frame), side)
    match = _IMAGE_PATH.match(tokens[0]) if tokens else None
    if match:
        for extra in tokens[1:]:
            other = _IMAGE_PATH.match(extra)
            if not other or (other["date"], other["drive"], other["frame"]) != (
                match["date"],
                match["drive"],
                match["frame"],
            ):
                raise ValueError(f"second path {extra!r} is not an image of the same frame")
        return RawFrame(match["date"], match["drive"], int(match["frame"]), _SIDE_OF_CAMERA[match["camera"]])
    raise ValueError("expected '<date>/<drive> <frame> l|r' or '<date>/<drive>/image_0X/data/<frame>.<ext>'")


def read_split(path: str | os.PathLike) -> list[RawFrame]:
    """Every frame of a split file, in file order (duplicates are an error: they would be scored twice)."""
    path = Path(path)
    try:
        lines = path.read_text().splitlines()
    except (OSError, UnicodeDecodeError) as error:
        raise InputError(f"{path}: cannot read split file ({error.__class__.__name__})") from None
    frames: list[RawFrame] = []
    seen: dict[RawFrame, int] = {}
    for number, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        try:
            frame = parse_split_line(line)
        except (ValueError, InputError) as error:
            raise InputError(f"{path}: line {number}: {line.strip()!r}: {error}") from None
        if frame in seen:
            raise InputError(f"{path}: line {number}: frame {frame.frame_id} already on line {seen[frame]}")
        seen[frame] = number
        frames.append(frame)
    if not frames:
        raise InputError(f"{path}: no frames in split file")
    return frames
