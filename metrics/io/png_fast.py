"""The PNG files the suite decodes without asking OpenCV what is wrong with them: only perfectly ordinary ones.

A file is *ordinary* when it is exactly what a normal PNG writer produces and libpng reads without a word:
the signature; a correct IHDR (colour type 0, 2, 4 or 6 at a bit depth libpng accepts, width and height
within libpng's limits of 1,000,000, compression and filter method 0, interlace 0 or 1); then only tEXt,
tIME and pHYs chunks with valid contents where libpng allows them; one unbroken run of non-empty IDAT
chunks; IEND, empty, as the last bytes of the file; every CRC right. Its image data must be one complete
zlib stream with a 32 KiB window, inflating to exactly the bytes the header implies, every row's filter
type 0-4, and a correct Adler-32. :func:`inflate` checks all of that (with ISA-L's inflate, ``isal``, ~2.4x
zlib's; zlib without it) and returns the scanlines, or None for anything else: a damaged, truncated or
merely unusual file (a palette, gAMA, an unknown chunk, a chunk between IDAT chunks, a duplicated IHDR,
trailing bytes ...), which the caller hands to OpenCV unchanged and under guard (:mod:`monosf.metrics.io.image_io`),
so OpenCV alone decides what such a file holds or why it is refused.

An ordinary file then decodes in one of two ways, both equal to what OpenCV makes of the original file:

* :func:`unfilter16`: 16-bit gray or RGB, not interlaced, every row filtered with None, Sub or Up (what
  OpenCV's PNG writer produces, so every prediction this suite or a cv2-based method writes): the filters
  undo as whole-array numpy operations (Sub is a running byte sum along the row, Up a running byte sum down
  the column, both modulo 256), no OpenCV at all;
* :func:`stored_png`: anything else (Average / Paeth rows, other depths, Adam7) is re-wrapped with its
  checked scanlines in *stored* (uncompressed) deflate blocks, for OpenCV to unfilter: libpng then copies
  instead of inflating, so the file is inflated once, by the faster inflater, and libpng has nothing left
  to complain about.
"""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass

import numpy as np

try:
    from isal import isal_zlib as _inflater
except ImportError:  # pragma: no cover - the dependency is declared; this keeps odd platforms working
    _inflater = zlib

SIGNATURE = b"\x89PNG\r\n\x1a\n"
# zlib's own and ISA-L's error classes (isal's IsalError is neither an OSError nor a zlib.error)
INFLATE_ERRORS: tuple[type[BaseException], ...] = tuple({zlib.error, _inflater.error, ValueError, OSError})
# libpng's default user limits on width and height (png_set_user_limits is never called by OpenCV)
LIBPNG_MAX_SIZE = 1_000_000
# Deflate codes 258 bytes in at best 2 bits: no stream inflates to more than 1032x its length.
MAX_DEFLATE_RATIO = 1032
_DEPTHS = {0: (1, 2, 4, 8, 16), 2: (8, 16), 3: (1, 2, 4, 8), 4: (8, 16), 6: (8, 16)}
_SAMPLES = {0: 1, 2: 3, 3: 1, 4: 2, 6: 4}  # colour type -> samples per pixel
_ORDINARY_COLOURS = (0, 2, 4, 6)  # a palette (3) needs PLTE (and maybe tRNS): left to OpenCV
_ADAM7 = ((0, 0, 8, 8), (4, 0, 8, 8), (0, 4, 4, 8), (2, 0, 4, 4), (0, 2, 2, 4), (1, 0, 2, 2), (0, 1, 1, 2))
_SUB, _UP, _LAST_FILTER = 1, 2, 4
_MAX_TEXT_CHUNKS = 16  # libpng keeps at most 1000 ancillary chunks (its "chunk cache"); stay far below
_MAX_TEXT_BYTES = 1 << 16
_STORED_BLOCK = 65535  # the largest stored deflate block
_IDAT = b"IDAT"
_IEND_CHUNK = b"\0\0\0\0IEND\xaeB`\x82"


def _crc(*parts) -> int:
    crc = 0
    for part in parts:
        crc = _inflater.crc32(part, crc)
    return crc


@dataclass(frozen=True)
class Header:
    """The fields of a valid IHDR."""

    width: int
    height: int
    depth: int
    colour: int
    interlace: int

    @property
    def channels(self) -> int:
        return _SAMPLES[self.colour]

    def row_bytes(self, width: int) -> int:
        """Bytes of one filtered row of ``width`` pixels, without its filter-type byte."""
        return (width * self.channels * self.depth + 7) // 8

    @property
    def passes(self) -> list[tuple[int, int]]:
        """(width, height) of every non-empty pass: the whole image, or Adam7's seven sub-images."""
        if not self.interlace:
            return [(self.width, self.height)]
        sizes = []
        for x0, y0, dx, dy in _ADAM7:
            w = (self.width - x0 + dx - 1) // dx if self.width > x0 else 0
            h = (self.height - y0 + dy - 1) // dy if self.height > y0 else 0
            if w and h:
                sizes.append((w, h))
        return sizes

    @property
    def raw_size(self) -> int:
        """Bytes the image data inflates to: every row of every pass with its filter-type byte."""
        return sum(h * (1 + self.row_bytes(w)) for w, h in self.passes)


def read_header(data: bytes) -> Header | None:
    """The IHDR of a PNG whose first chunk is a correct IHDR that libpng accepts; None otherwise."""
    if len(data) < 33 or not data.startswith(SIGNATURE) or data[8:16] != b"\0\0\0\x0dIHDR":
        return None
    if _crc(memoryview(data)[12:29]) != struct.unpack_from(">I", data, 29)[0]:
        return None
    width, height, depth, colour, compression, filtering, interlace = struct.unpack_from(">IIBBBBB", data, 16)
    if not (1 <= width <= LIBPNG_MAX_SIZE and 1 <= height <= LIBPNG_MAX_SIZE):
        return None
    if depth not in _DEPTHS.get(colour, ()) or compression or filtering or interlace > 1:
        return None
    return Header(width, height, depth, colour, interlace)


def refusal(data: bytes) -> str | None:
    """Why OpenCV is certain to refuse a PNG, found without decoding it (None: no such reason).

    Two reasons, both checked so that no decoder allocates what a damaged header declares: a chunk before
    IEND whose length runs past the end of the file (OpenCV reads such a chunk into memory before finding
    out: 2 GB for a tEXt claiming 2 GB), and a header claiming more pixels than the file can hold (OpenCV
    allocates the image, then fails on the missing data, or refuses it as too large). libpng reads every
    chunk up to IEND, so a file with either flaw can never decode.
    """
    pos = len(SIGNATURE)
    while pos + 8 <= len(data):
        length, kind = struct.unpack_from(">I4s", data, pos)
        if length > 0x7FFFFFFF or pos + 12 + length > len(data):
            name = kind.decode("latin-1") if kind.isalpha() else repr(kind)
            return f"truncated: its {name} chunk at byte {pos} claims {length} bytes, the file ends first"
        if kind == b"IEND":
            break
        pos += 12 + length
    header = read_header(data)
    if header is None or header.raw_size <= MAX_DEFLATE_RATIO * len(data):
        return None
    return (
        f"its header claims {header.width}x{header.height} pixels, more than its {len(data)} bytes can hold"
    )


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


def diagnose(data: bytes) -> str:
    """A short structural reason why ``data`` is not a readable PNG, for when the decoder gave none."""
    if not data.startswith(SIGNATURE):
        return "truncated in its signature" if SIGNATURE.startswith(data) else "not a PNG file"
    pos = len(SIGNATURE)
    while pos + 8 <= len(data):
        length, kind = struct.unpack_from(">I4s", data, pos)
        name = kind.decode("latin-1") if kind.isalpha() else repr(kind)
        if length > 0x7FFFFFFF:
            return f"{name} chunk at byte {pos}: length {length} out of range"
        if pos + 12 + length > len(data):
            return f"truncated: the file ends inside its {name} chunk"
        if (
            _crc(memoryview(data)[pos + 4 : pos + 8 + length])
            != struct.unpack_from(">I", data, pos + 8 + length)[0]
        ):
            return f"{name} chunk: CRC error"
        if kind == b"IEND":
            return "corrupt"
        pos += 12 + length
    return "truncated: the file ends before its IEND chunk"


def _keyword_ok(keyword: bytes) -> bool:
    """A tEXt keyword as the PNG specification defines it: 1-79 printable Latin-1 characters, single spaces."""
    return (
        1 <= len(keyword) <= 79
        and all(32 <= c <= 126 or c >= 161 for c in keyword)
        and not keyword.startswith(b" ")
        and not keyword.endswith(b" ")
        and b"  " not in keyword
    )


def _text_ok(payload: memoryview) -> bool:
    body = bytes(payload)
    keyword, separator, text = body.partition(b"\0")
    return bool(separator) and len(body) <= _MAX_TEXT_BYTES and _keyword_ok(keyword) and b"\0" not in text


def _time_ok(payload: memoryview) -> bool:
    if len(payload) != 7:
        return False
    _year, month, day, hour, minute, second = struct.unpack(">HBBBBB", payload)
    return 1 <= month <= 12 and 1 <= day <= 31 and hour <= 23 and minute <= 59 and second <= 60


@dataclass(frozen=True)
class Layout:
    """An ordinary PNG's header and where its image data lies."""

    header: Header
    idat: tuple[memoryview, ...]  # the IDAT payloads, in order
    idat_start: int  # offset of the first IDAT chunk
    idat_end: int  # offset just past the last IDAT chunk


def layout(data: bytes) -> Layout | None:
    """The chunk structure of an ordinary PNG (see the module docstring), or None for any other file."""
    header = read_header(data)
    if header is None or header.colour not in _ORDINARY_COLOURS:
        return None
    view = memoryview(data)
    idat: list[memoryview] = []
    idat_start = idat_end = 0
    stage = 0  # 0: before IDAT, 1: in the IDAT run, 2: after it
    texts = 0
    seen_time = seen_phys = False
    pos = 33
    while True:
        if pos + 12 > len(data):
            return None
        length, kind = struct.unpack_from(">I4s", data, pos)
        end = pos + 12 + length
        if length > 0x7FFFFFFF or end > len(data):
            return None
        if _crc(view[pos + 4 : end - 4]) != struct.unpack_from(">I", data, end - 4)[0]:
            return None
        payload = view[pos + 8 : end - 4]
        if kind == _IDAT:
            if stage == 2 or not length:
                return None
            if stage == 0:
                stage, idat_start = 1, pos
            idat.append(payload)
            idat_end = end
        elif kind == b"IEND":
            if stage == 0 or length or end != len(data):
                return None
            break
        else:
            stage = 2 if stage else 0
            if kind == b"tEXt":
                texts += 1
                if texts > _MAX_TEXT_CHUNKS or not _text_ok(payload):
                    return None
            elif kind == b"tIME":
                if seen_time or not _time_ok(payload):
                    return None
                seen_time = True
            elif kind == b"pHYs":
                if stage or seen_phys or length != 9 or payload[8] > 1:
                    return None
                seen_phys = True
            else:
                return None
        pos = end
    compressed = sum(len(part) for part in idat)
    if header.raw_size > MAX_DEFLATE_RATIO * compressed:
        return None  # cannot hold the image: refused by the caller (see refusal) before any allocation
    return Layout(header, tuple(idat), idat_start, idat_end)


@dataclass(frozen=True)
class Scanlines:
    """An ordinary PNG's checked image data: every row with its filter-type byte, as inflated."""

    data: bytes  # the whole file
    layout: Layout
    raw: bytes
    filters: np.ndarray  # the filter type of every row (of every pass), uint8


def _row_starts(header: Header) -> np.ndarray:
    """Offsets of every row's filter-type byte in the inflated data."""
    starts, offset = [], 0
    for width, height in header.passes:
        stride = 1 + header.row_bytes(width)
        starts.append(offset + stride * np.arange(height))
        offset += stride * height
    return np.concatenate(starts)


def inflate(data: bytes) -> Scanlines | None:
    """Check that ``data`` is an ordinary PNG and inflate its image data; None for any other file."""
    found = layout(data)
    if found is None:
        return None
    stream = found.idat[0] if len(found.idat) == 1 else b"".join(found.idat)
    if len(stream) < 6:
        return None
    cmf, flg = stream[0], stream[1]
    # zlib header: deflate with a 32 KiB window, no preset dictionary. A smaller declared window makes
    # zlib (libpng) refuse distances ISA-L accepts: leave such streams to OpenCV.
    if cmf != 0x78 or (cmf << 8 | flg) % 31 or flg & 0x20:
        return None
    size = found.header.raw_size
    inflater = _inflater.decompressobj()
    try:
        raw = inflater.decompress(stream, size + 1)
    except INFLATE_ERRORS:
        return None
    if len(raw) != size or not inflater.eof or inflater.unconsumed_tail or inflater.unused_data:
        return None
    filters = np.frombuffer(raw, dtype=np.uint8)[_row_starts(found.header)]
    if filters.max(initial=0) > _LAST_FILTER:
        return None
    return Scanlines(data, found, raw, filters)


def unfilter16(scanlines: Scanlines) -> np.ndarray | None:
    """The samples of a 16-bit gray / RGB, non-interlaced file whose rows use only None, Sub and Up filters.

    Returns them **as stored**: an H x W (gray) or H x W x 3 (R, G, B) array of dtype ``>u2`` (convert with
    ``astype``), or None when the file is not of that kind.
    """
    header = scanlines.layout.header
    if header.depth != 16 or header.colour not in (0, 2) or header.interlace:
        return None
    filters = scanlines.filters
    if filters.max() > _UP:
        return None  # Average / Paeth rows need a per-pixel recurrence: OpenCV undoes those
    height, width, channels = header.height, header.width, header.channels
    pixel_bytes = 2 * channels
    rows = np.frombuffer(scanlines.raw, dtype=np.uint8).reshape(height, 1 + width * pixel_bytes)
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


def decode_png16_be(data: bytes) -> np.ndarray | None:
    """:func:`unfilter16` of an ordinary file; None for a file that is not ordinary or not of that kind."""
    scanlines = inflate(data)
    return None if scanlines is None else unfilter16(scanlines)


def stored_png(scanlines: Scanlines) -> bytes:
    """The same PNG with its image data re-encoded as stored deflate blocks (one IDAT chunk per block).

    Every other chunk is kept byte for byte, so a decoder sees the same header, metadata and scanlines.
    """
    data, found, raw = scanlines.data, scanlines.layout, scanlines.raw
    view = memoryview(raw)
    parts: list[bytes | memoryview] = [memoryview(data)[: found.idat_start]]

    def chunk(*payload: bytes | memoryview) -> None:
        parts.append(struct.pack(">I", sum(len(p) for p in payload)) + _IDAT)
        parts.extend(payload)
        parts.append(struct.pack(">I", _crc(_IDAT, *payload)))

    chunk(b"\x78\x01")  # zlib header: deflate, 32 KiB window, no dictionary
    for start in range(0, len(raw), _STORED_BLOCK):
        block = view[start : start + _STORED_BLOCK]
        final = start + _STORED_BLOCK >= len(raw)
        chunk(struct.pack("<BHH", final, len(block), len(block) ^ 0xFFFF), block)
    chunk(struct.pack(">I", _inflater.adler32(raw)))
    parts.append(memoryview(data)[found.idat_end :])
    return b"".join(parts)
