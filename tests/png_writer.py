"""A PNG writer for tests, byte by byte (struct + zlib), that can also write every kind of broken file.

:func:`build` turns an :class:`Image` (samples, header fields, per-row filter types, IDAT split, extra chunks)
into bytes following the PNG specification: Adam7 passes, sub-byte packing, the five row filters computed
from the raw bytes (None, Sub, Up, Average, Paeth). :func:`chunks` and :func:`replace_chunk` help the fuzz
tests break one thing in a valid file while keeping every CRC they do not mean to break.
"""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass, field

import numpy as np

SIGNATURE = b"\x89PNG\r\n\x1a\n"
SAMPLES = {0: 1, 2: 3, 3: 1, 4: 2, 6: 4}
ADAM7 = ((0, 0, 8, 8), (4, 0, 8, 8), (0, 4, 4, 8), (2, 0, 4, 4), (0, 2, 2, 4), (1, 0, 2, 2), (0, 1, 1, 2))


def chunk(kind: bytes, payload: bytes) -> bytes:
    return struct.pack(">I", len(payload)) + kind + payload + struct.pack(">I", zlib.crc32(kind + payload))


@dataclass
class Image:
    """What :func:`build` writes. ``samples``: H x W x channels integers below 2**depth."""

    samples: np.ndarray
    depth: int
    colour: int
    interlace: int = 0
    filters: list[int] | None = None  # per row of the serialised passes, cycled; None: all zero
    idat_pieces: int = 1
    level: int = 6
    wbits: int = 15
    before: list[bytes] = field(default_factory=list)  # whole chunks between IHDR and IDAT
    between: list[bytes] = field(default_factory=list)  # after the first IDAT piece
    after: list[bytes] = field(default_factory=list)  # between the last IDAT and IEND
    palette: bytes | None = None  # PLTE payload (written first among "before")


def _row_bytes(values: np.ndarray, depth: int) -> bytes:
    """One row's samples (flattened) as PNG stores them: big-endian 16-bit, bytes, or packed MSB first."""
    if depth == 16:
        return values.astype(">u2").tobytes()
    if depth == 8:
        return values.astype(np.uint8).tobytes()
    per_byte = 8 // depth
    padded = np.zeros(-(-values.size // per_byte) * per_byte, dtype=np.uint8)
    padded[: values.size] = values
    groups = padded.reshape(-1, per_byte).astype(np.uint16)
    shifts = depth * np.arange(per_byte - 1, -1, -1)
    return (groups << shifts).sum(axis=1).astype(np.uint8).tobytes()


def _filter(row: np.ndarray, prior: np.ndarray, kind: int, bpp: int) -> np.ndarray:
    """PNG filter ``kind`` of one row (uint8), computed from the raw bytes as the specification defines."""
    x = row.astype(np.int16)
    b = prior.astype(np.int16)
    a, c = np.zeros_like(x), np.zeros_like(b)
    if len(x) > bpp:
        a[bpp:], c[bpp:] = x[:-bpp], b[:-bpp]
    if kind == 0:
        predictor = np.zeros_like(x)
    elif kind == 1:
        predictor = a
    elif kind == 2:
        predictor = b
    elif kind == 3:
        predictor = (a + b) // 2
    else:
        p = a + b - c
        pa, pb, pc = np.abs(p - a), np.abs(p - b), np.abs(p - c)
        predictor = np.where((pa <= pb) & (pa <= pc), a, np.where(pb <= pc, b, c))
    return ((x - predictor) % 256).astype(np.uint8)


def scanlines(image: Image) -> bytes:
    """The filtered image data (before compression)."""
    height, width = image.samples.shape[:2]
    channels = SAMPLES[image.colour]
    bpp = max(1, channels * image.depth // 8)
    passes = [(0, 0, 1, 1)] if not image.interlace else ADAM7
    out = bytearray()
    row_index = 0
    for x0, y0, dx, dy in passes:
        sub = image.samples[y0::dy, x0::dx]
        if sub.shape[0] == 0 or sub.shape[1] == 0:
            continue
        prior = None
        for r in range(sub.shape[0]):
            raw = np.frombuffer(_row_bytes(sub[r].reshape(-1), image.depth), dtype=np.uint8)
            if prior is None:
                prior = np.zeros_like(raw)
            kind = image.filters[row_index % len(image.filters)] if image.filters else 0
            out.append(kind)
            out += _filter(raw, prior, kind, bpp).tobytes() if kind <= 4 else raw.tobytes()
            prior = raw
            row_index += 1
    return bytes(out)


def compress(data: bytes, level: int = 6, wbits: int = 15) -> bytes:
    compressor = zlib.compressobj(level, zlib.DEFLATED, wbits)
    return compressor.compress(data) + compressor.flush()


def ihdr(
    width: int, height: int, depth: int, colour: int, interlace: int = 0, method=0, filtering=0
) -> bytes:
    return chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, depth, colour, method, filtering, interlace))


def split(stream: bytes, pieces: int) -> list[bytes]:
    if pieces <= 1 or len(stream) < 2:
        return [stream]
    cuts = np.linspace(0, len(stream), min(pieces, len(stream)) + 1).astype(int)
    return [stream[a:b] for a, b in zip(cuts[:-1], cuts[1:], strict=True) if b > a]


def build(image: Image, stream: bytes | None = None) -> bytes:
    """The PNG file of ``image`` (``stream``: use this zlib stream instead of compressing the scanlines)."""
    height, width = image.samples.shape[:2]
    if stream is None:
        stream = compress(scanlines(image), image.level, image.wbits)
    parts = [SIGNATURE, ihdr(width, height, image.depth, image.colour, image.interlace)]
    if image.palette is not None:
        parts.append(chunk(b"PLTE", image.palette))
    parts += image.before
    pieces = split(stream, image.idat_pieces)
    parts.append(chunk(b"IDAT", pieces[0]))
    parts += image.between
    parts += [chunk(b"IDAT", piece) for piece in pieces[1:]]
    parts += image.after
    parts.append(chunk(b"IEND", b""))
    return b"".join(parts)


def chunks(data: bytes) -> list[tuple[int, bytes, bytes]]:
    """(offset, type, payload) of every chunk, read leniently (stops at the first one that does not fit)."""
    found, pos = [], 8
    while pos + 12 <= len(data):
        length, kind = struct.unpack_from(">I4s", data, pos)
        if pos + 12 + length > len(data):
            break
        found.append((pos, kind, data[pos + 8 : pos + 8 + length]))
        pos += 12 + length
    return found


def replace_chunk(data: bytes, offset: int, kind: bytes, payload: bytes) -> bytes:
    """``data`` with the chunk at ``offset`` replaced by a correct chunk of ``kind`` and ``payload``."""
    length = struct.unpack_from(">I", data, offset)[0]
    return data[:offset] + chunk(kind, payload) + data[offset + 12 + length :]


def random_image(rng: np.random.Generator, colour: int, depth: int, max_side: int = 21) -> Image:
    """Random samples of an odd-or-even random size, a random filter per row, a random IDAT split."""
    height, width = (int(v) for v in rng.integers(1, max_side + 1, size=2))
    channels = SAMPLES[colour]
    top = 2**depth
    samples = rng.integers(0, top, size=(height, width, channels), dtype=np.int64)
    if rng.random() < 0.3:  # smooth content compresses with long back references
        samples = (np.arange(width)[None, :, None] * np.ones((height, 1, channels), np.int64) * 7) % top
    image = Image(samples, depth, colour)
    image.filters = [int(f) for f in rng.integers(0, 5, size=int(rng.integers(1, 8)))]
    image.interlace = int(rng.random() < 0.3)
    image.idat_pieces = int(rng.choice([1, 1, 2, 3, 7]))
    image.level = int(rng.integers(0, 10))
    if colour == 3:
        entries = int(rng.integers(2**depth // 2 + 1, 2**depth + 1))
        image.samples = rng.integers(0, entries, size=(height, width, 1))
        image.palette = rng.integers(0, 256, size=3 * entries, dtype=np.uint8).tobytes()
    return image
