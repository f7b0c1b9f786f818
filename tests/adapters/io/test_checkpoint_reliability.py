"""Damaged checkpoints are refused before loading: zip CRC-32s, the official size/sha256 where known.

Every case damages a copy of the real checkpoint file ``../shared/reference/selfmonosf/selfmonosf_random_seed0.ckpt``
(torch's zip format, official layout) and runs it through the loaders and the commands that load weights.
"""

from __future__ import annotations

import hashlib
import io
import struct
import zipfile

import cv2
import numpy as np
import pytest
import torch
from monosf.adapters import registry
from monosf.adapters.io.checkpoint_files import read_verified
from monosf.adapters.selfmonosf.checkpoint import load_checkpoint, read_state_dict
from monosf.adapters.selfmonosf.network import MonoSceneFlow
from monosf.bench.cli import main
from monosf.metrics.errors import InputError

from tests.conftest import shared_path

OFFICIAL_NAME = "checkpoint_kitti_split.ckpt"


@pytest.fixture(scope="module")
def original() -> bytes:
    return shared_path("reference", "selfmonosf", "selfmonosf_random_seed0.ckpt").read_bytes()


def _flipped(data: bytes, offset: int, count: int) -> bytes:
    damaged = bytearray(data)
    for i in range(offset, offset + count):
        damaged[i] ^= 0xFF
    return bytes(damaged)


def _member_data_offset(data: bytes, name_end: str) -> tuple[int, int]:
    """(offset of the stored bytes, size) of the first member whose name ends with ``name_end``."""
    with zipfile.ZipFile(io.BytesIO(data)) as archive:
        info = next(i for i in archive.infolist() if i.filename.endswith(name_end))
    name_length, extra_length = struct.unpack_from("<HH", data, info.header_offset + 26)
    return info.header_offset + 30 + name_length + extra_length, info.compress_size


def _central_directory(data: bytes) -> int:
    return data.rindex(b"PK\x01\x02")


DAMAGES = {
    # what the issue reported: 4 KiB flipped in the middle of the file (inside a tensor)
    "4KiB-mid-file": lambda d: _flipped(d, len(d) // 2, 4096),
    "1-byte-in-tensor": lambda d: _flipped(d, _member_data_offset(d, "data/0")[0] + 10, 1),
    "1-byte-in-data.pkl": lambda d: _flipped(d, _member_data_offset(d, "data.pkl")[0] + 100, 1),
    "local-header-name": lambda d: _flipped(d, 30 + 3, 1),
    "central-directory-crc": lambda d: _flipped(d, _central_directory(d) + 16, 1),
    "truncated-half": lambda d: d[: len(d) // 2],
    "truncated-last-byte": lambda d: d[:-1],
}


@pytest.fixture(params=sorted(DAMAGES))
def damaged(request, original, tmp_path):
    path = tmp_path / "checkpoints" / "damaged.ckpt"
    path.parent.mkdir()
    path.write_bytes(DAMAGES[request.param](original))
    return path


def test_the_untouched_file_passes_the_checks(original, tmp_path):
    path = tmp_path / "copy.ckpt"
    path.write_bytes(original)
    verified = read_verified(path, known={})
    assert verified.checks == ("zip-crc",)
    assert verified.sha256 == hashlib.sha256(original).hexdigest()
    info = load_checkpoint(MonoSceneFlow(), path, known={})
    assert info.sha256 == verified.sha256 and info.layout == "official"


def test_torch_alone_loads_the_4kib_flip_the_check_refuses_it(original, tmp_path):
    path = tmp_path / "flipped.ckpt"
    path.write_bytes(DAMAGES["4KiB-mid-file"](original))
    torch.load(path, map_location="cpu", weights_only=True)  # the reason for the check: no CRC test in torch
    with pytest.raises(InputError, match="Bad CRC-32 for file") as error:
        read_state_dict(path)
    assert str(error.value).startswith(f"{path}: not a readable PyTorch checkpoint (damaged zip archive")


def test_every_damage_is_one_input_error_naming_the_file(damaged):
    with pytest.raises(InputError) as error:
        load_checkpoint(MonoSceneFlow(), damaged)
    message = str(error.value)
    assert message.startswith(f"{damaged}: not a readable PyTorch checkpoint") and "\n" not in message


def _one_line_exit_2(capsys, code: int, command: str, path) -> None:
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.count("\n") == 1 and err.startswith(f"monosf {command}: error: {path}: "), err


@pytest.mark.parametrize("damage", ["4KiB-mid-file", "central-directory-crc"])
def test_predict_refuses_a_damaged_checkpoint(damage, original, tmp_path, capsys):
    data = shared_path("kitti", "selfmonosf_demo_000139")
    path = tmp_path / "bad.ckpt"
    path.write_bytes(DAMAGES[damage](original))
    out = tmp_path / "pred"
    args = ["predict", "--adapter", "selfmonosf", "--checkpoint", str(path), "--data", str(data)]
    _one_line_exit_2(capsys, main([*args, "--out", str(out), "--threads", "2"]), "predict", path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.ckpt"]


def test_variant_adapters_refuse_a_damaged_checkpoint(original, tmp_path, capsys):
    """The ablation adapters load through the same checks (the file fails before its keys are compared)."""
    from monosf.adapters.selfmonosf_variants.variant_adapters import FlowOnlyAdapter, MonoDepthAdapter

    path = tmp_path / "bad.ckpt"
    path.write_bytes(DAMAGES["1-byte-in-tensor"](original))
    for adapter in (FlowOnlyAdapter, MonoDepthAdapter):
        with pytest.raises(InputError, match="damaged zip archive"):
            adapter(checkpoint=str(path))


def test_export_onnx_refuses_a_damaged_checkpoint(original, tmp_path, capsys):
    path = tmp_path / "bad.ckpt"
    path.write_bytes(DAMAGES["4KiB-mid-file"](original))
    out = tmp_path / "model.onnx"
    _one_line_exit_2(
        capsys, main(["export-onnx", "--checkpoint", str(path), "--out", str(out)]), "export-onnx", path
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.ckpt"]


def test_bench_refuses_a_damaged_checkpoint(original, tmp_path, capsys):
    path = tmp_path / "bad.ckpt"
    path.write_bytes(DAMAGES["4KiB-mid-file"](original))
    out = tmp_path / "bench.json"
    args = ["bench", "selfmonosf", "--checkpoint", str(path), "--json", str(out), "--no-floor"]
    _one_line_exit_2(capsys, main(args), "bench", path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.ckpt"]


RUN_EXPERIMENT = """
id = "ckpt_test"
title = "Damaged checkpoint"
paper_label = "table:ckpt-test"

[[columns]]
metric = "D1-all"
header = "D1-all"

[[rows]]
id = "self-mono-sf"
label = "Self-Mono-SF"
data = "kitti-2015-train"
[rows.runs.sceneflow]
adapter = "selfmonosf"
checkpoint = "full_model_kitti/checkpoint_kitti_split.ckpt"
protocol = "devkit"
"""


def test_run_refuses_a_damaged_checkpoint_before_running_anything(original, tmp_path, capsys):
    from tests.example_data import write_example

    gt, _pred = write_example(tmp_path / "data", n_frames=2, height=40, width=120, seed=1)
    (gt / "image_2").mkdir()
    for i in range(2):
        for suffix in ("10", "11"):
            cv2.imwrite(str(gt / "image_2" / f"{i:06d}_{suffix}.png"), np.full((40, 120, 3), 128, np.uint8))
    checkpoint = tmp_path / "checkpoints" / "full_model_kitti" / OFFICIAL_NAME
    checkpoint.parent.mkdir(parents=True)
    checkpoint.write_bytes(DAMAGES["4KiB-mid-file"](original))
    experiment = tmp_path / "ckpt_test.toml"
    experiment.write_text(RUN_EXPERIMENT)
    results = tmp_path / "results"
    args = ["run", str(experiment), "--data", f"kitti-2015-train={gt}", "--results", str(results)]
    code = main([*args, "--checkpoint-dir", str(tmp_path / "checkpoints"), "--threads", "2"])
    _one_line_exit_2(capsys, code, "run", checkpoint)
    assert not results.exists()


# --- the registry's record of official checkpoints ----------------------------------------------------


def test_builtin_records_are_well_formed_and_name_their_specs_checkpoints():
    """No official file's hash could be verified here, so the table is empty; whatever it holds must be
    a checkpoint of the spec, a positive size and a 64-hex sha256 (AdapterSpec refuses anything else)."""
    for spec in registry.available().values():
        for name, (size, sha256) in spec.checkpoint_digests.items():
            assert name in spec.checkpoints and size > 0 and len(sha256) == 64
    assert registry.checkpoint_records() == {}
    with pytest.raises(ValueError, match="not one of its checkpoints"):
        registry.AdapterSpec("x", "model", "depth", "", "m:f", checkpoint_digests={"a.ckpt": (1, "0" * 64)})
    with pytest.raises(ValueError, match="64-hex sha256"):
        registry.AdapterSpec(
            "x",
            "model",
            "depth",
            "",
            "m:f",
            checkpoints=("a.ckpt",),
            checkpoint_digests={"a.ckpt": (1, "ab")},
        )


@pytest.fixture
def record(original):
    """A record made from the real file, as one for a released checkpoint would be."""
    return {f"full_model_kitti/{OFFICIAL_NAME}": (len(original), hashlib.sha256(original).hexdigest())}


def test_a_file_matching_its_record_loads(original, record, tmp_path):
    path = tmp_path / "full_model_kitti" / OFFICIAL_NAME
    path.parent.mkdir()
    path.write_bytes(original)
    assert read_verified(path, record).checks == ("official-sha256", "zip-crc")
    load_checkpoint(MonoSceneFlow(), path, record)


def test_a_file_differing_from_its_record_is_refused(original, record, tmp_path):
    path = tmp_path / "full_model_kitti" / OFFICIAL_NAME
    path.parent.mkdir()
    # A re-saved file: valid zip and CRCs, same weights, different bytes.
    buffer = io.BytesIO()
    torch.save(torch.load(io.BytesIO(original), weights_only=True), buffer)
    path.write_bytes(buffer.getvalue())
    assert buffer.getvalue() != original
    with pytest.raises(InputError, match=rf"^{path}: .*the official full_model_kitti/{OFFICIAL_NAME}"):
        read_verified(path, record)
    path.write_bytes(original[:-1])
    with pytest.raises(
        InputError, match=rf"{len(original) - 1} bytes, but the official .* has {len(original)}"
    ):
        read_verified(path, record)
    path.write_bytes(DAMAGES["1-byte-in-tensor"](original))  # same size
    with pytest.raises(InputError, match="sha256 .* differs from the official"):
        read_verified(path, record)


def test_a_file_of_another_name_is_not_held_to_the_record(original, record, tmp_path):
    path = tmp_path / "my_finetuned.ckpt"
    buffer = io.BytesIO()
    torch.save(torch.load(io.BytesIO(original), weights_only=True), buffer)
    path.write_bytes(buffer.getvalue())
    assert read_verified(path, record).checks == ("zip-crc",)


# --- legacy (non-zip) torch files: no checksums inside -----------------------------------------------


@pytest.fixture
def legacy(original, tmp_path):
    path = tmp_path / "full_model_kitti" / OFFICIAL_NAME
    path.parent.mkdir()
    torch.save(
        torch.load(io.BytesIO(original), weights_only=True), path, _use_new_zipfile_serialization=False
    )
    assert not zipfile.is_zipfile(path)
    return path


def test_legacy_file_loads_and_its_truncation_is_refused(legacy):
    verified = read_verified(legacy, known={})
    assert verified.checks == ()  # nothing inside to check: only its sha256 identifies it
    load_checkpoint(MonoSceneFlow(), legacy, known={})
    legacy.write_bytes(verified.data[: len(verified.data) // 2])
    with pytest.raises(InputError, match="not a readable PyTorch checkpoint"):
        load_checkpoint(MonoSceneFlow(), legacy, known={})


def test_legacy_file_damage_is_caught_by_the_official_record(legacy):
    data = legacy.read_bytes()
    record = {OFFICIAL_NAME: (len(data), hashlib.sha256(data).hexdigest())}
    assert read_verified(legacy, record).checks == ("official-sha256",)
    legacy.write_bytes(_flipped(data, len(data) // 2, 4096))
    with pytest.raises(InputError, match="differs from the official"):
        load_checkpoint(MonoSceneFlow(), legacy, record)
