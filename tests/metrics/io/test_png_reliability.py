"""Damaged PNG files give one clean error line everywhere: the reader, threads, worker processes, the CLI.

Real files written to tmp_path (no mocks): a valid KITTI map, then one damage each. At the CLI, ``monosf score``
on a prediction folder holding one damaged file must exit 2 with exactly one stderr line naming the file (no
``libpng`` line, no traceback) and leave no output folder.
"""

from __future__ import annotations

import os
import pickle
import shutil
import struct
import subprocess
import sys
import threading
import zlib

import cv2
import numpy as np
import pytest
from monosf.bench.cli import main
from monosf.metrics.errors import InputError
from monosf.metrics.io import image_io, kitti_png, png_fast

from tests import png_writer as w
from tests.conftest import REPO
from tests.example_data import write_example


def _disparity_png(height: int = 40, width: int = 120, seed: int = 0) -> bytes:
    rng = np.random.default_rng(seed)
    values = rng.integers(1, 65536, size=(height, width), dtype=np.uint16)
    return cv2.imencode(".png", values)[1].tobytes()


def _flow_png(height: int = 40, width: int = 120, seed: int = 0) -> bytes:
    rng = np.random.default_rng(seed)
    values = rng.integers(0, 65536, size=(height, width, 3), dtype=np.uint16)
    values[..., 0] = 1
    return cv2.imencode(".png", values)[1].tobytes()


def _idat(data: bytes) -> tuple[int, int, bytes]:
    """(start, end, joined payloads) of the IDAT run of a file (OpenCV writes one chunk per 8 KiB or so)."""
    found = [(offset, payload) for offset, kind, payload in w.chunks(data) if kind == b"IDAT"]
    start, (last, last_payload) = found[0][0], found[-1]
    return start, last + 12 + len(last_payload), b"".join(payload for _, payload in found)


def _with_stream(data: bytes, stream: bytes) -> bytes:
    """``data`` with its image data replaced by one IDAT chunk holding ``stream``."""
    start, end, _ = _idat(data)
    return data[:start] + w.chunk(b"IDAT", stream) + data[end:]


def _damaged_deflate(data: bytes) -> bytes:
    """A deflate stream ISA-L itself refuses (an invalid block type), every chunk CRC right."""
    stream = _idat(data)[2]
    damaged = bytearray(stream)
    damaged[2] |= 0b110  # BTYPE = 11: reserved, an error in every inflater
    return _with_stream(data, bytes(damaged))


def _bad_adler(data: bytes) -> bytes:
    stream = _idat(data)[2]
    return _with_stream(data, stream[:-4] + struct.pack(">I", zlib.adler32(b"other") & 0xFFFFFFFF))


def _bad_crc(data: bytes) -> bytes:
    damaged = bytearray(data)
    damaged[_idat(data)[1] - 1] ^= 0xFF  # the last byte of the last IDAT chunk's CRC
    return bytes(damaged)


def _duplicated_ihdr(data: bytes) -> bytes:
    return data[:33] + data[8:33] + data[33:]


def _chunk_between_idat(data: bytes) -> bytes:
    start, end, stream = _idat(data)
    half = len(stream) // 2
    pieces = (
        w.chunk(b"IDAT", stream[:half]) + w.chunk(b"tEXt", b"Comment\0hi") + w.chunk(b"IDAT", stream[half:])
    )
    return data[:start] + pieces + data[end:]


def _oversized_ihdr(data: bytes) -> bytes:
    return w.replace_chunk(data, 8, b"IHDR", struct.pack(">II", 100_000, 100_000) + data[24:29])


def _bad_filter_byte(data: bytes) -> bytes:
    raw = bytearray(zlib.decompress(_idat(data)[2]))
    raw[0] = 9
    return _with_stream(data, zlib.compress(bytes(raw)))


def _wrong_bit_depth(data: bytes) -> bytes:
    return w.replace_chunk(data, 8, b"IHDR", data[16:24] + bytes([12]) + data[25:29])


def _eight_bit(data: bytes) -> bytes:
    image = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
    return cv2.imencode(".png", (image >> 8).astype(np.uint8))[1].tobytes()


DAMAGES = {
    "bad chunk CRC": (_bad_crc, "CRC error"),
    "truncated": (lambda d: d[: len(d) // 2], "truncated"),
    "damaged deflate stream": (_damaged_deflate, "libpng"),
    "bad Adler-32": (_bad_adler, "incorrect data check"),
    "duplicated IHDR": (_duplicated_ihdr, "IHDR"),
    "chunk between IDAT chunks": (_chunk_between_idat, "Not enough image data"),
    "oversized IHDR": (_oversized_ihdr, "100000x100000"),
    "bad filter byte": (_bad_filter_byte, "filter"),
    "invalid bit depth": (_wrong_bit_depth, "bit depth"),
    "missing IEND": (lambda d: d[:-12], "truncated"),
    "8-bit instead of 16-bit": (_eight_bit, "expected a 16-bit"),
    "not a PNG": (lambda d: b"GIF89a" + d[6:], "not a readable PNG"),
    "empty file": (lambda d: b"", "empty file"),
}


def _one_line(error: InputError, label: str, needle: str) -> None:
    message = str(error)
    assert "\n" not in message and message.startswith(f"{label}: ") and needle in message, message
    copy = pickle.loads(pickle.dumps(error))
    assert type(copy) is InputError and str(copy) == message


@pytest.mark.parametrize("damage", list(DAMAGES))
def test_each_damage_is_one_picklable_input_error_and_silent(damage, capfd):
    make, needle = DAMAGES[damage]
    for good, reader in (
        (_disparity_png(), kitti_png.read_disparity_raw),
        (_flow_png(), kitti_png.read_flow_rgb),
    ):
        bad = make(good)
        if bad:
            try:
                reference = cv2.imdecode(np.frombuffer(bad, np.uint8), cv2.IMREAD_UNCHANGED)
            except cv2.error:
                reference = None
            assert reference is None or reference.dtype != np.uint16, "the damage must make OpenCV refuse"
        capfd.readouterr()
        with pytest.raises(InputError) as info:
            reader(bad, "pred/000000_10.png")
        _one_line(info.value, "pred/000000_10.png", needle)
        assert capfd.readouterr().err == ""


def test_isal_errors_are_caught_as_the_decoders_own_class():
    """ISA-L's IsalError is not an OSError: the inflate step must name it, and never raise it."""
    from isal import isal_zlib

    assert isal_zlib.error in png_fast.INFLATE_ERRORS and zlib.error in png_fast.INFLATE_ERRORS
    bad = _damaged_deflate(_disparity_png())
    with pytest.raises(isal_zlib.error):
        isal_zlib.decompress(_idat(bad)[2])
    assert png_fast.inflate(bad) is None and png_fast.decode_png16_be(bad) is None


def test_an_oversized_header_is_refused_before_opencv_allocates_it():
    """30000 x 30000 x 3 x 16 bit = 5.4 GB, inside OpenCV's pixel limit: OpenCV would allocate it first."""
    data = w.replace_chunk(_flow_png(), 8, b"IHDR", struct.pack(">II", 30_000, 30_000) + _flow_png()[24:29])
    assert png_fast.refusal(data) is not None
    with pytest.raises(InputError, match="claims 30000x30000 pixels, more than its"):
        kitti_png.read_flow_rgb(data, "big.png")


def test_a_chunk_claiming_2_gb_is_refused_without_allocating_it(tmp_path):
    """OpenCV reads a chunk before IDAT into memory at its declared length (2 GB touched for this tEXt):
    the suite refuses the file first. Peak RSS of a fresh process stays far below the declared size."""
    data = _disparity_png(4, 4)[:33] + struct.pack(">I", 0x7FFFFFF0) + b"tEXt" + b"x" * 64
    path = tmp_path / "long.png"
    path.write_bytes(data)
    code = (
        "import resource, sys\nfrom monosf.metrics.io import kitti_png\nfrom monosf.metrics.errors import InputError\n"
        "before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss\n"
        "try:\n    kitti_png.read_disparity_raw(sys.argv[1])\nexcept InputError as e:\n    print(e)\n"
        "print((resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before) // 1024)\n"
    )
    done = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True, text=True, cwd=REPO)
    message, grown_mb = done.stdout.strip().splitlines()
    assert done.returncode == 0 and done.stderr == "", done.stderr
    assert message.startswith(f"{path}: not a readable PNG") and "tEXt chunk" in message, message
    assert int(grown_mb) < 100, f"{grown_mb} MB allocated"


def test_opencvs_own_size_limit_is_one_line_too(tmp_path):
    """cv2.error (OpenCV's pixel limit, here lowered to 100) becomes the same one-line InputError."""
    path = tmp_path / "map.png"
    # Paeth rows: OpenCV unfilters them (Sub-filtered 16-bit gray would be decoded without OpenCV)
    samples = np.random.default_rng(0).integers(0, 65536, size=(20, 30, 1))
    path.write_bytes(w.build(w.Image(samples, 16, 0, filters=[4])))
    code = (
        "import sys\nfrom monosf.metrics.io import kitti_png\nfrom monosf.metrics.errors import InputError\n"
        "try:\n    kitti_png.read_disparity_raw(sys.argv[1])\nexcept InputError as e:\n    print(e)\n"
    )
    env = {**os.environ, "OPENCV_IO_MAX_IMAGE_PIXELS": "100"}
    done = subprocess.run(
        [sys.executable, "-c", code, str(path)], capture_output=True, text=True, env=env, cwd=REPO
    )
    assert done.returncode == 0 and done.stderr == "", done.stderr
    line = done.stdout.strip()
    assert len(line.splitlines()) == 1 and line.startswith(f"{path}: not a readable PNG") and "OpenCV" in line


def test_quiet_decoding_passes_other_output_through_and_keeps_the_decoders_reason(capfd):
    started, written = threading.Event(), threading.Event()

    def other_thread():
        started.wait(5)
        os.write(2, b"progress line of another thread\n")
        written.set()

    def decoder():
        started.set()
        written.wait(5)
        os.write(2, b"libpng warning: iCCP: known incorrect sRGB profile\n")
        os.write(2, b"libpng error: IDAT: incorrect data check\n")
        os.write(
            2,
            b"[ WARN:0@0.012] global grfmt_png.cpp:792 readFromStreamOrBuffer PNG input buffer is incomplete\n",
        )
        return 42

    thread = threading.Thread(target=other_thread)
    thread.start()
    result, error, reasons = image_io.quietly(decoder)
    thread.join()
    assert (result, error) == (42, None)
    assert reasons == [
        "libpng: iCCP: known incorrect sRGB profile",
        "libpng: IDAT: incorrect data check",
        "OpenCV: PNG input buffer is incomplete",
    ]
    assert capfd.readouterr().err == "progress line of another thread\n"


def test_threads_decoding_good_and_damaged_files_together_stay_silent_and_right(capfd):
    """Prefetch threads: quiet (locked, fd 2 redirected) and ordinary (unlocked) decodes at the same time."""
    good = [_disparity_png(seed=s) for s in range(3)]
    paeth = [
        w.build(w.Image(np.random.default_rng(s).integers(0, 65536, (30, 50, 1)), 16, 0, filters=[4, 3]))
        for s in range(3)
    ]
    bad = [make(good[0]) for make, _ in list(DAMAGES.values())[:10]]
    expected = [cv2.imdecode(np.frombuffer(d, np.uint8), cv2.IMREAD_UNCHANGED) for d in good + paeth]
    capfd.readouterr()
    failures: list[str] = []

    def work(offset: int) -> None:
        for i in range(60):
            k = (i + offset) % (len(good) + len(paeth) + len(bad))
            if k < len(good) + len(paeth):
                data = (good + paeth)[k]
                if not np.array_equal(kitti_png.read_disparity_raw(data, "x.png"), expected[k]):
                    failures.append(f"wrong pixels in file {k}")
            else:
                try:
                    kitti_png.read_disparity_raw(bad[k - len(good) - len(paeth)], "x.png")
                    failures.append(f"damaged file {k} decoded")
                except InputError as error:
                    if "\n" in str(error):
                        failures.append(str(error))

    threads = [threading.Thread(target=work, args=(n * 7,)) for n in range(3)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert not failures, failures[:5]
    assert capfd.readouterr().err == ""


def test_fork_while_quiet_decoding_is_possible():
    """The fork hooks hold the capture lock across fork: a child starts with the real stderr."""
    if not hasattr(os, "fork"):
        pytest.skip("no fork")
    pid = os.fork()
    if pid == 0:  # child: the lock is free and fd 2 is the parent's stderr
        os._exit(0 if image_io._GUARD.acquire(timeout=5) else 1)
    _, status = os.waitpid(pid, 0)
    assert os.waitstatus_to_exitcode(status) == 0


# ------------------------------------------------------------------------------------------ the CLI


@pytest.fixture(scope="module")
def example(tmp_path_factory):
    root = tmp_path_factory.mktemp("png-cli")
    gt, pred = write_example(root / "data", n_frames=2, height=30, width=90, seed=5)
    return gt, pred, root


CLI_CASES = [(damage, folder) for damage in DAMAGES for folder in ("disp_0", "flow")]


@pytest.mark.parametrize(("damage", "folder"), CLI_CASES)
def test_score_with_a_damaged_prediction_png_exits_2_with_one_line(example, damage, folder, tmp_path, capfd):
    gt, pred_source, _ = example
    pred = tmp_path / "pred"
    shutil.copytree(pred_source, pred)
    target = pred / folder / "000001_10.png"
    make, _needle = DAMAGES[damage]
    target.write_bytes(make(target.read_bytes()))
    out = tmp_path / "out"
    capfd.readouterr()
    code = main(["score", str(gt), str(pred), "--out", str(out), "--quiet"])
    captured = capfd.readouterr()
    lines = captured.err.strip().splitlines()
    assert code == 2, captured.err
    assert len(lines) == 1 and lines[0].startswith("monosf score: error: ") and str(target) in lines[0], lines
    assert not any(line.startswith(("libpng", "[ WARN", "[ERROR", "Traceback")) for line in lines)
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pred"], "staging left behind"


@pytest.mark.parametrize("damage", ["damaged deflate stream", "oversized IHDR", "bad Adler-32"])
def test_score_in_a_subprocess_with_workers_prints_exactly_one_line(example, damage, tmp_path):
    """The real process's stderr (C-level writes included) with two scoring workers: one line, exit 2."""
    gt, pred_source, _ = example
    pred = tmp_path / "pred"
    shutil.copytree(pred_source, pred)
    target = pred / "disp_0" / "000000_10.png"
    target.write_bytes(DAMAGES[damage][0](target.read_bytes()))
    out = tmp_path / "out"
    command = [
        sys.executable,
        "-m",
        "monosf.bench.cli",
        "score",
        str(gt),
        str(pred),
        "--out",
        str(out),
        "--quiet",
    ]
    done = subprocess.run([*command, "--workers", "2"], capture_output=True, text=True, cwd=REPO, timeout=120)
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2, done.stderr
    assert len(lines) == 1 and lines[0].startswith("monosf score: error: ") and str(target) in lines[0], lines
    assert not out.exists()
