"""Fuzz test of the suite's PNG reader against OpenCV on generated files, valid and broken.

The property, for every file: the suite's reader and ``cv2.imread(path, IMREAD_UNCHANGED)`` agree. Both decode
it to identical arrays (same dtype, shape, values), or both refuse it, the suite with one
:class:`~monosf.metrics.errors.InputError` line naming the file that survives pickling; and the suite prints nothing
on stderr either way (libpng's own lines included). The files are written byte by byte
(:mod:`tests.png_writer`) from fixed seeds: all five row filters mixed per row, Adam7, split IDAT, every
colour type and bit depth at odd and even sizes, extra chunks before / between / after the image data, and
one damage each (duplicated IHDR, bad CRC, truncation, damaged deflate stream, bad Adler-32, wrong header
fields, too little or too much data ...).
"""

from __future__ import annotations

import pickle
import struct
import zlib
from collections import Counter

import cv2
import numpy as np
import pytest
from monosf.metrics.errors import InputError
from monosf.metrics.io import image_io, kitti_png

from tests import png_writer as w

DEPTHS = {0: (1, 2, 4, 8, 16), 2: (8, 16), 3: (1, 2, 4, 8), 4: (8, 16), 6: (8, 16)}
ANCILLARY = [
    w.chunk(b"tEXt", b"Software\0monosf fuzz"),
    w.chunk(b"tIME", struct.pack(">HBBBBB", 2024, 5, 17, 12, 30, 0)),
    w.chunk(b"zTXt", b"Comment\0\0" + zlib.compress(b"hello")),
    w.chunk(b"gAMA", struct.pack(">I", 45455)),
    w.chunk(b"prVt", b"private ancillary data"),
    w.chunk(b"tEXt", b"bad  keyword\0x"),
    w.chunk(b"tIME", struct.pack(">HBBBBB", 2024, 13, 40, 25, 61, 99)),
]


def _valid(rng: np.random.Generator) -> w.Image:
    colour = int(rng.choice(list(DEPTHS)))
    return w.random_image(rng, colour, int(rng.choice(DEPTHS[colour])))


def _stream(data: bytes) -> tuple[list[tuple[int, bytes, bytes]], bytes]:
    found = w.chunks(data)
    return found, b"".join(payload for _, kind, payload in found if kind == b"IDAT")


def _restream(image: w.Image, stream: bytes) -> bytes:
    return w.build(image, stream)


def _kitti16(rng: np.random.Generator) -> w.Image:
    """A KITTI-like 16-bit gray or RGB map (what the scorers read)."""
    return w.random_image(rng, int(rng.choice([0, 2])), 16, max_side=33)


# Each mutation takes (rng, image) and returns the file's bytes.
def valid(rng, image):
    return w.build(image)


def ancillary_chunks(rng, image):
    picks = [ANCILLARY[int(i)] for i in rng.integers(0, len(ANCILLARY), size=3)]
    image.before, image.between, image.after = (
        [picks[0]],
        [picks[1]] if rng.random() < 0.5 else [],
        [picks[2]],
    )
    image.idat_pieces = max(image.idat_pieces, 2)
    return w.build(image)


def chunk_between_idat(rng, image):
    image.idat_pieces = max(image.idat_pieces, 2)
    image.between = [ANCILLARY[int(rng.integers(0, len(ANCILLARY)))]]
    return w.build(image)


def duplicated_ihdr(rng, image):
    data = w.build(image)
    header = data[8:33]
    where = 33 if rng.random() < 0.5 else data.rindex(b"IEND") - 4
    return data[:where] + header + data[where:]


def bad_crc(rng, image):
    data = bytearray(w.build(image))
    offset, _kind, payload = w.chunks(bytes(data))[int(rng.integers(0, len(w.chunks(bytes(data)))))]
    data[offset + 8 + len(payload) + int(rng.integers(0, 4))] ^= 1 << int(rng.integers(0, 8))
    return bytes(data)


def truncated(rng, image):
    data = w.build(image)
    return data[: int(rng.integers(1, len(data)))]


def damaged_deflate(rng, image):
    data = w.build(image)
    _, stream = _stream(data)
    damaged = bytearray(stream)
    if len(damaged) > 6:
        position = int(rng.integers(2, len(damaged) - 4))
        damaged[position] ^= int(rng.integers(1, 256))
    return _restream(image, bytes(damaged))


def bad_adler(rng, image):
    _, stream = _stream(w.build(image))
    damaged = bytearray(stream)
    damaged[-1 - int(rng.integers(0, 4))] ^= 1 << int(rng.integers(0, 8))
    return _restream(image, bytes(damaged))


def cut_stream(rng, image):
    _, stream = _stream(w.build(image))
    return _restream(image, stream[: int(rng.integers(2, len(stream)))])


def data_after_stream(rng, image):
    _, stream = _stream(w.build(image))
    return _restream(
        image, stream + bytes(rng.integers(0, 256, size=int(rng.integers(1, 9)), dtype=np.uint8))
    )


def extra_image_data(rng, image):
    """More scanline bytes than the header implies, inside one valid stream."""
    extra = bytes(int(rng.integers(1, 40)))
    return _restream(image, w.compress(w.scanlines(image) + extra))


def wrong_height(rng, image):
    data = w.build(image)
    height = struct.unpack_from(">I", data, 20)[0]
    new = max(1, height + int(rng.choice([-1, 1, 2])))
    return w.replace_chunk(data, 8, b"IHDR", data[16:20] + struct.pack(">I", new) + data[24:29])


def wrong_header_field(rng, image):
    data = w.build(image)
    fields = bytearray(data[16:29])
    choice = int(rng.integers(0, 6))
    if choice == 0:
        fields[8] = int(rng.choice([0, 3, 5, 7, 12, 32]))  # bit depth
    elif choice == 1:
        fields[9] = int(rng.choice([1, 5, 7, 8]))  # colour type
    elif choice == 2:
        fields[9] = int(rng.choice([0, 2, 3, 4, 6]))  # a valid colour type that does not fit the data
        fields[8] = int(rng.choice(DEPTHS[fields[9]]))
    elif choice == 3:
        fields[10] = 1  # compression method
    elif choice == 4:
        fields[11] = int(rng.choice([1, 64]))  # filter method
    else:
        fields[12] = 2  # interlace method
    return w.replace_chunk(data, 8, b"IHDR", bytes(fields))


def bad_filter_type(rng, image):
    raw = bytearray(w.scanlines(image))
    raw[0] = int(rng.integers(5, 256))
    return _restream(image, w.compress(bytes(raw)))


def huge_header(rng, image):
    data = w.build(image)
    side = int(rng.choice([100_000, 30_000, 1_000_001, 2**31 - 1, 2**31]))
    fields = struct.pack(">II", side, side if rng.random() < 0.5 else 1) + data[24:29]
    return w.replace_chunk(data, 8, b"IHDR", fields)


def end_of_file(rng, image):
    data = w.build(image)
    iend = data.rindex(b"IEND") - 4
    choice = int(rng.integers(0, 4))
    if choice == 0:
        return data + bytes(rng.integers(0, 256, size=int(rng.integers(1, 20)), dtype=np.uint8))
    if choice == 1:
        return data[:iend]  # no IEND
    if choice == 2:
        return data[:iend] + w.chunk(b"IEND", b"xy")
    return data[:iend] + w.chunk(b"IEND", b"") + w.chunk(b"tEXt", b"late\0chunk")


def empty_idat(rng, image):
    data = w.build(image)
    first = data.index(b"IDAT") - 4
    return data[:first] + w.chunk(b"IDAT", b"") + data[first:]


def tiny_idat_chunks(rng, image):
    image.idat_pieces = 10_000  # one byte per chunk
    return w.build(image)


def small_window(rng, image):
    image.wbits = int(rng.integers(9, 15))
    return w.build(image)


def lying_window(rng, image):
    """A stream compressed with a 32 KiB window whose header claims a smaller one: libpng refuses the back
    references beyond the declared window (here whole repeated rows of 600-1200 bytes), ISA-L does not."""
    width = int(rng.integers(100, 201))
    row = rng.integers(0, 65536, size=(1, width, 3))
    image = w.Image(np.tile(row, (int(rng.integers(2, 6)), 1, 1)), 16, 2, filters=[0])
    stream = w.compress(w.scanlines(image))
    cinfo = int(rng.integers(0, 7))
    cmf = (cinfo << 4) | 8
    flg = stream[1] & 0xE0
    flg |= (31 - ((cmf << 8 | flg) % 31)) % 31
    return _restream(image, bytes([cmf, flg]) + stream[2:])


def bad_chunk_length(rng, image):
    data = bytearray(w.build(image))
    offset = data.index(b"IDAT") - 4
    struct.pack_into(">I", data, offset, int(rng.choice([2**31, 2**32 - 1, len(data) * 4])))
    return bytes(data)


def oversized_chunk_length(rng, image):
    """An ancillary or critical chunk whose length field claims more than the file holds."""
    data = bytearray(w.build(image))
    offset, kind, _ = w.chunks(bytes(data))[int(rng.integers(1, len(w.chunks(bytes(data)))))]
    struct.pack_into(">I", data, offset, int(rng.choice([len(data), 2**20, 2**31 - 16])))
    return bytes(data)


def palette_trouble(rng, image):
    if image.colour != 3:
        image = w.random_image(rng, 3, int(rng.choice(DEPTHS[3])))
    choice = int(rng.integers(0, 3))
    if choice == 0:
        image.palette = None  # no PLTE
    elif choice == 1:
        image.palette = image.palette[: 3 * max(1, len(image.palette) // 6)]  # samples beyond the palette
    else:
        image.after = [w.chunk(b"PLTE", image.palette)]  # PLTE after IDAT
    return w.build(image)


MUTATIONS = {
    valid: 160,
    ancillary_chunks: 40,
    chunk_between_idat: 20,
    duplicated_ihdr: 20,
    bad_crc: 40,
    truncated: 40,
    damaged_deflate: 60,
    bad_adler: 20,
    cut_stream: 20,
    data_after_stream: 15,
    extra_image_data: 15,
    wrong_height: 20,
    wrong_header_field: 40,
    bad_filter_type: 15,
    huge_header: 10,
    end_of_file: 20,
    empty_idat: 10,
    tiny_idat_chunks: 10,
    small_window: 15,
    lying_window: 15,
    bad_chunk_length: 10,
    oversized_chunk_length: 10,
    palette_trouble: 15,
}


def cases():
    """(name, bytes, KITTI-like) of every generated file: every second one starts from a 16-bit gray / RGB
    map; seeds fixed per case."""
    index = 0
    for mutation, count in MUTATIONS.items():
        for k in range(count):
            rng = np.random.default_rng(1000 + index)
            index += 1
            kitti_like = bool(k % 2)
            image = _kitti16(rng) if kitti_like else _valid(rng)
            yield f"{mutation.__name__}-{k:03d}", mutation(rng, image), kitti_like


def _opencv(path) -> np.ndarray | None:
    try:
        return cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    except cv2.error:
        return None


def _check_refusal(error: InputError, path) -> None:
    message = str(error)
    assert "\n" not in message and message.startswith(f"{path}: "), message
    copy = pickle.loads(pickle.dumps(error))
    assert type(copy) is InputError and str(copy) == message


def test_suite_reader_agrees_with_opencv_on_every_generated_file(tmp_path, capfd):
    tally: Counter = Counter()
    disagreements = []
    for name, data, _kitti_like in cases():
        path = tmp_path / f"{name}.png"
        path.write_bytes(data)
        reference = _opencv(path)
        capfd.readouterr()  # OpenCV's own chatter is not ours
        try:
            ours = kitti_png.read_png(path)
        except InputError as error:
            ours = error
        from_bytes = None
        try:
            from_bytes = kitti_png.read_png(data, str(path))
        except InputError as error:
            from_bytes = error
        printed = capfd.readouterr()
        assert printed.err == "" and printed.out == "", (name, printed)
        if reference is None:
            if not isinstance(ours, InputError) or not isinstance(from_bytes, InputError):
                disagreements.append((name, "OpenCV refuses, the suite decodes"))
                continue
            _check_refusal(ours, path)
            _check_refusal(from_bytes, path)
            tally["both refuse"] += 1
            continue
        for got in (ours, from_bytes):
            if isinstance(got, InputError):
                disagreements.append((name, f"OpenCV decodes, the suite refuses: {got}"))
                break
            if (
                got.dtype != reference.dtype
                or got.shape != reference.shape
                or not np.array_equal(got, reference)
            ):
                disagreements.append((name, "different pixels"))
                break
        else:
            tally["both decode"] += 1
    assert not disagreements, disagreements[:10]
    total = sum(MUTATIONS.values())
    assert tally["both decode"] + tally["both refuse"] == total
    assert tally["both decode"] >= 200 and tally["both refuse"] >= 200, tally


def test_the_scorers_readers_agree_with_opencv_on_16_bit_maps(tmp_path, capfd):
    """The readers the scorer uses (disparity: gray, flow: RGB in file order) on the same kinds of files."""
    checked = Counter()
    for name, data, kitti_like in cases():
        if not kitti_like:
            continue
        reference = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
        capfd.readouterr()
        colour = data[25] if len(data) > 25 else None
        reader = kitti_png.read_flow_rgb if colour == 2 else kitti_png.read_disparity_raw
        fits = (
            reference is not None
            and reference.dtype == np.uint16
            and reference.ndim == (3 if colour == 2 else 2)
        )
        if fits and reference.ndim == 3 and reference.shape[2] != 3:
            fits = False
        try:
            got = reader(data, name)
        except InputError as error:
            assert not fits, (name, str(error))
            _check_refusal(error, name)
            checked["refused"] += 1
        else:
            assert fits, name
            np.testing.assert_array_equal(got, reference[..., ::-1] if colour == 2 else reference)
            checked["decoded"] += 1
        assert capfd.readouterr().err == "", name
    assert checked["decoded"] >= 60 and checked["refused"] >= 60, checked


@pytest.mark.parametrize("depth", [8, 16])
@pytest.mark.parametrize("channels", [1, 3])
def test_every_filter_type_and_adam7_decode_to_the_written_samples(depth, channels):
    """The generator itself is right: OpenCV and the suite return the very samples written."""
    rng = np.random.default_rng(depth * 10 + channels)
    for filters in ([0], [1], [2], [3], [4], [4, 3, 2, 1, 0]):
        for interlace in (0, 1):
            image = w.Image(
                rng.integers(0, 2**depth, size=(13, 11, channels)),
                depth,
                0 if channels == 1 else 2,
                interlace,
                filters,
                idat_pieces=3,
            )
            data = w.build(image)
            expected = image.samples[..., 0] if channels == 1 else image.samples[..., ::-1]
            expected = expected.astype(np.uint16 if depth == 16 else np.uint8)
            np.testing.assert_array_equal(kitti_png.read_png(data), expected)
            np.testing.assert_array_equal(
                cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED), expected
            )


def test_the_input_image_reader_agrees_with_opencv_imread_color(tmp_path, capfd):
    """Model inputs and error-map backgrounds (``IMREAD_COLOR``, any colour type) on every third file."""
    tally = Counter()
    for index, (name, data, _kitti_like) in enumerate(cases()):
        if index % 3:
            continue
        path = tmp_path / f"{name}.png"
        path.write_bytes(data)
        try:
            reference = cv2.imread(str(path), cv2.IMREAD_COLOR)
        except cv2.error:
            reference = None
        capfd.readouterr()
        try:
            got = image_io.read_rgb(path)
        except InputError as error:
            assert reference is None, (name, str(error))
            _check_refusal(error, path)
            tally["both refuse"] += 1
        else:
            assert reference is not None, name
            np.testing.assert_array_equal(got, reference[..., ::-1], err_msg=name)
            tally["both decode"] += 1
        assert capfd.readouterr().err == "", name
    assert tally["both decode"] >= 60 and tally["both refuse"] >= 60, tally
