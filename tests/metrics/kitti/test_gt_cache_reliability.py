"""Damaged GT cache entries are detected by their CRC-32, never used, and rebuilt from the GT.

Real entries written by ``monosf score --gt-cache`` for real KITTI frames
(``../shared/reference/devkit/real3_classical``) or for the generated example, then really damaged.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from monosf.bench.cli import main
from monosf.metrics.io.kitti_layout import open_ground_truth
from monosf.metrics.kitti.frame_data import gt_file_hashes, read_gt_bytes
from monosf.metrics.kitti.gt_cache import FORMAT_VERSION, _checksum, _unpack, cache_key

from tests.example_data import write_example


def _score(gt, pred, out, *extra) -> int:
    return main(["score", str(gt), str(pred), "--out", str(out), "--quiet", *extra])


def _tree(folder: Path) -> dict[str, bytes]:
    """Every file under ``folder`` (relative path -> bytes)."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def _array_offset(path: Path, prefix: str) -> int:
    """File offset of the first array whose name starts with ``prefix``."""
    data = path.read_bytes()
    length = int.from_bytes(data[:8], "little")
    header = json.loads(data[8 : 8 + length])
    name = next(n for n in header if n.startswith(prefix))
    return 8 + length + header[name]["offset"]


def _flip(path: Path, offset: int, count: int = 64) -> None:
    data = bytearray(path.read_bytes())
    for i in range(offset, offset + count):
        data[i] ^= 0x5A
    path.write_bytes(bytes(data))


def _noted(stderr: str) -> dict[str, Path]:
    """Frame id -> entry path, as the ``note:`` lines of a run name them."""
    found = {}
    for line in stderr.splitlines():
        if line.startswith("note: GT cache entry "):
            frame = line.split("(GT frame ")[1].split()[0]
            found[frame] = Path(line.split()[4])
    return found


def _entry_of(cache: Path, gt: Path, frame_id: str) -> Path:
    """Where the cache keeps ``frame_id``'s GT: the name is a digest of its GT files' hashes."""
    contents = read_gt_bytes(open_ground_truth(gt), frame_id)
    return cache / f"{cache_key(gt_file_hashes(frame_id, contents))}.gt"


def test_damaged_entries_are_rebuilt_and_devkit_files_stay_identical(shared, tmp_path, capsys):
    case = shared("reference", "devkit", "real3_classical")
    gt, pred = case / "gt", case / "pred"
    cache = tmp_path / "cache"
    assert _score(gt, pred, tmp_path / "clean") == 0
    assert _score(gt, pred, tmp_path / "cold", "--gt-cache", str(cache)) == 0
    entries = sorted(cache.glob("*.gt"))
    assert len(entries) == 3
    clean = {p: p.read_bytes() for p in entries}
    # Three kinds of damage, one per frame: GT values, a scoring-plan array, a truncation.
    _flip(entries[0], _array_offset(entries[0], "values/") + 1000)
    _flip(entries[1], _array_offset(entries[1], "plan/") + 1000)
    entries[2].write_bytes(clean[entries[2]][: len(clean[entries[2]]) // 2])
    damaged = {p: p.read_bytes() for p in entries}
    # The damage matters: the two flipped entries, given a CRC that matches, change the devkit files.
    forged = tmp_path / "forged"
    forged.mkdir()
    for entry in entries[:2]:
        content = damaged[entry][:-4]
        (forged / entry.name).write_bytes(content + _checksum(entry.stem, content).to_bytes(4, "little"))
    shutil.copytree(cache / "states", forged / "states")
    assert _score(gt, pred, tmp_path / "forged-out", "--gt-cache", str(forged)) == 0
    assert _tree(tmp_path / "forged-out" / "devkit") != _tree(tmp_path / "clean" / "devkit")
    capsys.readouterr()
    assert _score(gt, pred, tmp_path / "damaged", "--gt-cache", str(cache)) == 0
    err = capsys.readouterr().err
    notes = [line for line in err.splitlines() if line.startswith("note: GT cache entry")]
    assert len(notes) == 3, err  # one line per damaged entry, not one per lookup
    assert all(str(gt) in line and "damaged" in line for line in notes)
    assert "CRC-32 mismatch" in err
    assert _tree(tmp_path / "damaged" / "devkit") == _tree(tmp_path / "clean" / "devkit")
    assert _tree(tmp_path / "damaged" / "devkit") == _tree(tmp_path / "cold" / "devkit")
    for name in ("per_frame.csv", "table.md"):
        assert (tmp_path / "damaged" / name).read_bytes() == (tmp_path / "clean" / name).read_bytes()
    # Rebuilt byte for byte; the next run uses them silently.
    assert {p: p.read_bytes() for p in entries} == clean
    assert _score(gt, pred, tmp_path / "warm", "--gt-cache", str(cache)) == 0
    assert "note:" not in capsys.readouterr().err
    assert _tree(tmp_path / "warm" / "devkit") == _tree(tmp_path / "clean" / "devkit")


@pytest.fixture
def cached_example(tmp_path, capsys):
    gt, pred = write_example(tmp_path / "data", n_frames=4, height=40, width=120, seed=5)
    cache = tmp_path / "cache"
    assert _score(gt, pred, tmp_path / "clean", "--gt-cache", str(cache)) == 0
    capsys.readouterr()
    return gt, pred, cache, tmp_path


def _rescore(cached_example, capsys, name: str) -> str:
    gt, pred, cache, tmp = cached_example
    assert _score(gt, pred, tmp / name, "--gt-cache", str(cache)) == 0
    assert _tree(tmp / name / "devkit") == _tree(tmp / "clean" / "devkit")
    return capsys.readouterr().err


@pytest.mark.parametrize(
    "damage",
    ["header", "index", "values", "foreground", "plan", "crc", "truncated", "empty", "appended"],
)
def test_each_kind_of_damage_is_noted_and_rebuilt(cached_example, capsys, damage):
    _gt, _pred, cache, _tmp = cached_example
    entry = sorted(cache.glob("*.gt"))[1]
    original = entry.read_bytes()
    if damage == "header":
        _flip(entry, 20, 8)
    elif damage in ("index", "values", "foreground", "plan"):
        _flip(entry, _array_offset(entry, damage if damage == "foreground" else f"{damage}/"), 16)
    elif damage == "crc":
        _flip(entry, len(original) - 4, 4)
    elif damage == "truncated":
        entry.write_bytes(original[:-1])
    elif damage == "empty":
        entry.write_bytes(b"")
    else:
        entry.write_bytes(original + b"\0")
    err = _rescore(cached_example, capsys, "rescored")
    notes = [line for line in err.splitlines() if line.startswith("note:")]
    assert len(notes) == 1 and str(entry) in notes[0], err
    assert entry.read_bytes() == original


def test_note_names_the_frame_of_the_entry(cached_example, capsys):
    gt, _pred, cache, _tmp = cached_example
    for entry in cache.glob("*.gt"):
        _flip(entry, 30, 4)
    named = _noted(_rescore(cached_example, capsys, "rescored"))
    assert sorted(named) == ["000000", "000001", "000002", "000003"]
    for frame_id, entry in named.items():
        assert entry == _entry_of(cache, gt, frame_id)


def test_an_intact_entry_under_another_frames_name_is_refused(cached_example, capsys):
    """The CRC covers the entry's name: a valid entry copied over another one is not served."""
    _gt, _pred, cache, _tmp = cached_example
    first, second = sorted(cache.glob("*.gt"))[:2]
    original = second.read_bytes()
    shutil.copyfile(first, second)
    with pytest.raises(ValueError, match="CRC-32 mismatch"):
        _unpack(second.read_bytes(), second.stem)
    err = _rescore(cached_example, capsys, "rescored")
    assert str(second) in err and err.count("note:") == 1
    assert second.read_bytes() == original


def test_an_entry_in_the_previous_layout_is_never_used(cached_example, capsys):
    """Format 5 had no CRC; its entries are named differently (ignored) and its layout fails the check."""
    assert FORMAT_VERSION == "6"
    _gt, _pred, cache, _tmp = cached_example
    entry = sorted(cache.glob("*.gt"))[0]
    original = entry.read_bytes()
    entry.write_bytes(original[:-4])  # exactly the v5 layout of the same arrays
    err = _rescore(cached_example, capsys, "rescored")
    assert err.count("note:") == 1 and entry.read_bytes() == original


def test_damaged_entries_with_two_workers_give_identical_results(cached_example):
    gt, pred, cache, tmp = cached_example
    for entry in cache.glob("*.gt"):
        _flip(entry, _array_offset(entry, "values/"), 64)
    assert _score(gt, pred, tmp / "parallel", "--gt-cache", str(cache), "--workers", "2") == 0
    assert _tree(tmp / "parallel" / "devkit") == _tree(tmp / "clean" / "devkit")
    for entry in cache.glob("*.gt"):
        _unpack(entry.read_bytes(), entry.stem)  # rebuilt: passes the check
