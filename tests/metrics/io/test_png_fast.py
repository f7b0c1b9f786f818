"""The fast 16-bit PNG decoder equals OpenCV on every file it accepts, and leaves everything else to OpenCV."""

from __future__ import annotations

import struct
import zlib

import cv2
import numpy as np
import pytest
from monosf.metrics.errors import InputError
from monosf.metrics.io import kitti_png
from monosf.metrics.io.png_fast import decode_png16_be, iter_chunks

from tests.conftest import shared_path


def _chunk(kind: bytes, payload: bytes) -> bytes:
    return struct.pack(">I", len(payload)) + kind + payload + struct.pack(">I", zlib.crc32(kind + payload))


def _filter_row(row: bytes, previous: bytes, kind: int, bpp: int) -> bytes:
    """PNG row filters 0-2, straight from the specification (byte arithmetic modulo 256)."""
    if kind == 0:
        return row
    if kind == 1:
        return bytes((row[i] - (row[i - bpp] if i >= bpp else 0)) % 256 for i in range(len(row)))
    return bytes((row[i] - previous[i]) % 256 for i in range(len(row)))


def png16(image: np.ndarray, filters: list[int], extra: list[bytes] = ()) -> bytes:
    """A 16-bit gray (H x W) or RGB (H x W x 3) PNG whose row r is filtered with ``filters[r]``."""
    height, width = image.shape[:2]
    channels = 1 if image.ndim == 2 else 3
    stored = image.astype(">u2").tobytes()
    row_bytes = width * channels * 2
    previous = bytes(row_bytes)
    body = b""
    for r in range(height):
        row = stored[r * row_bytes : (r + 1) * row_bytes]
        body += bytes([filters[r]]) + _filter_row(row, previous, filters[r], 2 * channels)
        previous = row
    header = struct.pack(">IIBBBBB", width, height, 16, 0 if channels == 1 else 2, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n"
        + _chunk(b"IHDR", header)
        + b"".join(extra)
        + _chunk(b"IDAT", zlib.compress(body))
        + _chunk(b"IEND", b"")
    )


def _opencv(data: bytes) -> np.ndarray:
    image = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
    return image[..., ::-1] if image.ndim == 3 else image


@pytest.fixture
def rng():
    return np.random.default_rng(7)


@pytest.mark.parametrize("channels", [1, 3])
@pytest.mark.parametrize(
    "filters",
    [[0] * 6, [1] * 6, [2] * 6, [2, 1, 2, 2, 0, 2], [1, 2, 2, 0, 1, 2]],
    ids=["none", "sub", "up", "up-first-and-runs", "mixed"],
)
def test_none_sub_up_rows_decode_as_opencv_does(rng, channels, filters):
    shape = (6, 5) if channels == 1 else (6, 5, 3)
    image = rng.integers(0, 65536, size=shape, dtype=np.uint16)
    image[0, 0] = 65535  # byte wrap-around in every filter
    data = png16(image, filters)
    decoded = decode_png16_be(data)
    assert decoded is not None and decoded.dtype == np.dtype(">u2")
    np.testing.assert_array_equal(decoded.astype(np.uint16), image)
    np.testing.assert_array_equal(decoded.astype(np.uint16), _opencv(data))


def test_a_hand_computed_sub_row():
    # one gray row of two pixels: 0x0102, 0x03FF; Sub stores the second as (0x03 - 0x01, 0xFF - 0x02)
    body = bytes([1, 0x01, 0x02, 0x02, 0xFD])
    header = struct.pack(">IIBBBBB", 2, 1, 16, 0, 0, 0, 0)
    data = (
        b"\x89PNG\r\n\x1a\n"
        + _chunk(b"IHDR", header)
        + _chunk(b"IDAT", zlib.compress(body))
        + _chunk(b"IEND", b"")
    )
    np.testing.assert_array_equal(decode_png16_be(data).astype(np.uint16), [[0x0102, 0x03FF]])


def test_text_chunks_are_ignored_and_other_ancillary_chunks_left_to_opencv(rng):
    image = rng.integers(0, 65536, size=(3, 4), dtype=np.uint16)
    with_text = png16(image, [1, 1, 1], [_chunk(b"tEXt", b"Software\0test")])
    np.testing.assert_array_equal(decode_png16_be(with_text).astype(np.uint16), image)
    with_gamma = png16(image, [1, 1, 1], [_chunk(b"gAMA", struct.pack(">I", 45455))])
    assert decode_png16_be(with_gamma) is None


def test_files_outside_the_fast_path_return_none():
    body = b"".join(bytes([4]) + bytes(8) for _ in range(3))  # Paeth rows
    header = struct.pack(">IIBBBBB", 4, 3, 16, 0, 0, 0, 0)
    paeth = (
        b"\x89PNG\r\n\x1a\n"
        + _chunk(b"IHDR", header)
        + _chunk(b"IDAT", zlib.compress(body))
        + _chunk(b"IEND", b"")
    )
    assert decode_png16_be(paeth) is None
    np.testing.assert_array_equal(kitti_png.read_disparity_raw(paeth), np.zeros((3, 4), np.uint16))
    ok, eight_bit = cv2.imencode(".png", np.zeros((3, 4), np.uint8))
    assert decode_png16_be(eight_bit.tobytes()) is None
    assert decode_png16_be(b"not a png at all") is None


def test_a_crc_error_falls_back_to_opencv_which_refuses_the_file(rng):
    data = bytearray(png16(rng.integers(0, 65536, size=(3, 4), dtype=np.uint16), [1, 1, 1]))
    idat = data.index(b"IDAT")
    data[idat + 6] ^= 0xFF  # a byte of the compressed stream: the chunk CRC no longer matches
    assert decode_png16_be(bytes(data)) is None
    with pytest.raises(InputError, match="frame.png: not a readable PNG"):
        kitti_png.read_disparity_raw(bytes(data), "frame.png")


def test_truncated_image_data_is_left_to_opencv(rng):
    image = rng.integers(0, 65536, size=(3, 4), dtype=np.uint16)
    short = png16(image[:2], [1, 1])
    short = short.replace(struct.pack(">II", 4, 2), struct.pack(">II", 4, 3), 1)  # IHDR claims 3 rows
    assert decode_png16_be(short) is None


def test_kitti_readers_give_opencv_values_for_real_files():
    """Every 16-bit PNG of the shared KITTI data (GT maps, predictions of several writers): fast path or not,
    the readers return OpenCV's values."""
    root = shared_path("kitti")
    checked = fast = 0
    for path in sorted(root.rglob("*.png")):
        data = path.read_bytes()
        reference = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
        if reference.dtype != np.uint16:
            continue
        fast += decode_png16_be(data) is not None
        if reference.ndim == 2:
            np.testing.assert_array_equal(kitti_png.read_disparity_raw(data), reference)
        else:
            np.testing.assert_array_equal(kitti_png.read_flow_raw(data), reference)
            np.testing.assert_array_equal(kitti_png.read_flow_rgb(data), reference[..., ::-1])
        checked += 1
    assert checked >= 30 and fast >= 5


def test_too_much_image_data_is_left_to_opencv(rng):
    image = rng.integers(0, 65536, size=(3, 4), dtype=np.uint16)
    long = png16(image, [1, 1, 1]).replace(struct.pack(">II", 4, 3), struct.pack(">II", 4, 2), 1)
    long = long[:12] + long[12:33][:-4] + struct.pack(">I", zlib.crc32(long[12:29])) + long[33:]
    assert struct.unpack(">II", long[16:24]) == (4, 2)  # IHDR now claims 2 rows, 3 are stored
    assert [kind for kind, _ in iter_chunks(long)] == [b"IHDR", b"IDAT", b"IEND"]  # every CRC still right
    assert decode_png16_be(long) is None


def test_adaptive_filter_files_are_unfiltered_by_opencv(rng):
    """Paeth in row 1 of 40: not for the numpy path; OpenCV unfilters the re-wrapped scanlines."""
    image = rng.integers(0, 65536, size=(40, 8), dtype=np.uint16)
    height, width = image.shape
    stored = image.astype(">u2").tobytes()
    body = b"".join(
        bytes([4 if r == 1 else 0])
        + (bytes(2 * width) if r == 1 else stored[r * 2 * width : (r + 1) * 2 * width])
        for r in range(height)
    )
    header = struct.pack(">IIBBBBB", width, height, 16, 0, 0, 0, 0)
    data = (
        b"\x89PNG\r\n\x1a\n"
        + _chunk(b"IHDR", header)
        + _chunk(b"IDAT", zlib.compress(body))
        + _chunk(b"IEND", b"")
    )
    assert decode_png16_be(data) is None
    np.testing.assert_array_equal(kitti_png.read_disparity_raw(data), _opencv(data))
