"""A fast decoder for the PNG files KITTI maps come in, for the common case only.

Handled: 16-bit gray or RGB, non-interlaced, every row filtered with None, Sub or Up (what OpenCV's PNG
writer produces, so every prediction this suite or a cv2-based method writes), only chunks that carry no
pixel meaning (IHDR, IDAT, IEND, text, time, physical size), every CRC correct and exactly the image's
bytes inflated. Anything else returns None and the caller decodes with OpenCV, which then also decides
what is corrupt, so the two paths can never disagree on a file this one accepts.

Why it exists: inflating is ~90 % of decoding such a file and ISA-L's inflate (package ``isal``) is ~2.4x
zlib's here; PNG's None / Sub / Up filters undo as whole-array numpy operations (Sub is a running byte sum
along the row, Up a running byte sum down the column, both modulo 256). Without ``isal`` it uses zlib.
"""

from __future__ import annotations

import struct
import zlib

import numpy as np

try:
    from isal import isal_zlib as _inflater
except ImportError:  # pragma: no cover - the dependency is declared; this keeps odd platforms working
    _inflater = zlib

SIGNATURE = b"\x89PNG\r\n\x1a\n"
# Ancillary chunks that change nothing about the decoded samples (tRNS, sBIT, gAMA ... might, in OpenCV).
_NEUTRAL_CHUNKS = {b"tEXt", b"zTXt", b"iTXt", b"tIME", b"pHYs"}
_CHANNELS = {0: 1, 2: 3}  # colour type -> samples per pixel
_SUB, _UP = 1, 2  # row filter types; 0 (None) needs no undoing
_PROBE_ROWS = 16


def iter_chunks(data: bytes):
    """(type, payload) of every chunk up to IEND; raises ValueError on a malformed or CRC-failing chunk."""
    pos = len(SIGNATURE)
    while True:
        if pos + 8 > len(data):
            raise ValueError("truncated chunk header")
        length, kind = struct.unpack_from(">I4s", data, pos)
        end = pos + 8 + length
        if end + 4 > len(data):
            raise ValueError("truncated chunk")
        body = memoryview(data)[pos + 4 : end]  # type + payload, what the CRC covers
        (crc,) = struct.unpack_from(">I", data, end)
        if _inflater.crc32(body) != crc:
            raise ValueError("CRC mismatch")
        yield kind, body[4:]
        if kind == b"IEND":
            return
        pos = end + 4


def decode_png16_be(data: bytes) -> np.ndarray | None:
    """Decode a 16-bit gray / RGB PNG to its samples **as stored**: big-endian uint16, PNG channel order.

    Returns an H x W (gray) or H x W x 3 (R, G, B) array of dtype ``>u2`` (convert with ``astype``), or
    None when the file is outside what this decoder handles (see the module docstring).
    """
    if not data.startswith(SIGNATURE):
        return None
    # IHDR must come first: check it before paying for the CRCs of a file this decoder leaves to OpenCV
    if len(data) < 33 or data[12:16] != b"IHDR" or struct.unpack_from(">I", data, 8)[0] != 13:
        return None
    width, height, depth, colour, compression, filtering, interlace = struct.unpack_from(">IIBBBBB", data, 16)
    if depth != 16 or colour not in _CHANNELS or (compression, filtering, interlace) != (0, 0, 0):
        return None
    if width == 0 or height == 0:
        return None
    idat: list[memoryview] = []
    try:
        for kind, payload in iter_chunks(data):
            if kind == b"IDAT":
                idat.append(payload)
            elif kind not in (b"IHDR", b"IEND") and kind not in _NEUTRAL_CHUNKS:
                return None
    except ValueError:
        return None
    if not idat:
        return None
    channels = _CHANNELS[colour]
    pixel_bytes = 2 * channels
    stride = width * pixel_bytes + 1
    size = height * stride
    try:
        # Inflate the first rows alone: writers with adaptive filters (libpng's default, png++, PIL) use
        # Paeth from the first rows on, and those files go to OpenCV without paying for a full inflate.
        inflater = _inflater.decompressobj()
        head = inflater.decompress(b"".join(idat), min(size, _PROBE_ROWS * stride))
        if np.frombuffer(head, dtype=np.uint8)[::stride].max(initial=0) > _UP:
            return None
        inflated = head + inflater.decompress(inflater.unconsumed_tail, size - len(head))
        complete = inflater.eof and not inflater.unconsumed_tail and not inflater.unused_data
    except (zlib.error, ValueError, OSError):  # isal raises its own IsalError (an OSError)
        return None
    if not complete or len(inflated) != size:
        return None
    rows = np.frombuffer(inflated, dtype=np.uint8).reshape(height, stride)
    filters = rows[:, 0]
    if filters.max() > _UP:
        return None  # Average / Paeth rows need a per-pixel recurrence: leave those files to OpenCV
    samples = rows[:, 1:].reshape(height, width, pixel_bytes)
    sub = filters == _SUB
    if sub.all():  # OpenCV's writer filters every row with Sub
        image = np.cumsum(samples, axis=1, dtype=np.uint8)
    else:
        image = samples.copy()
        if sub.any():
            image[sub] = np.cumsum(samples[sub], axis=1, dtype=np.uint8)
    up_rows = np.flatnonzero(filters == _UP)
    if up_rows.size:
        # runs of consecutive Up rows: each run is its first predecessor plus a running sum down the run
        breaks = np.flatnonzero(np.diff(up_rows) != 1) + 1
        for run in np.split(up_rows, breaks):
            first, last = int(run[0]), int(run[-1]) + 1
            block = np.cumsum(samples[first:last], axis=0, dtype=np.uint8)
            if first > 0:
                block += image[first - 1]
            image[first:last] = block
    shape = (height, width) if channels == 1 else (height, width, channels)
    return image.view(">u2").reshape(shape)
