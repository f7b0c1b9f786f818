"""``monosf predict`` with ablation variants: official-layout hash-weight checkpoints, frame 000139 copied into a
KITTI folder, npz output compared with the golden evaluation outputs (tolerances in ``variants_support``).

The three cheapest variants run (MonoDepth, disparity-only, flow-only: one task each); the scene-flow
variants' prediction path is covered by the golden tests.
"""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
from monosf.bench.cli import main

from tests.variants_support import compare_to_golden, demo_image_path, hash_checkpoint, variant_dir

CASES = {
    # adapter: (golden folder, extra CLI arguments, npz array -> golden array)
    "monodepth-resnet18": ("MonoDepth_Baseline", [], {"disp_0": "out_disp_l_pp"}),
    "selfmonosf-disp-only": ("MonoSceneFlow_DispOnly", [], {"disp_0": "out_disp_l_pp"}),
    "selfmonosf-flow-only": (
        "MonoSceneFlow_FlowOnly",
        ["--set", "warp_mask_threshold=0.999"],
        {"flow": "out_flow_pp"},
    ),
}
PRODUCED = {"monodepth-resnet18": {"disp_0", "depth"}, "selfmonosf-disp-only": {"disp_0", "depth"}}


@pytest.fixture(scope="module")
def kitti_folder(tmp_path_factory):
    root = tmp_path_factory.mktemp("kitti")
    (root / "image_2").mkdir()
    for suffix in ("10", "11"):
        shutil.copy(demo_image_path(suffix), root / "image_2" / f"000139_{suffix}.png")
    return root


@pytest.mark.slow
@pytest.mark.parametrize("adapter", list(CASES))
def test_predict_writes_the_official_outputs(adapter, kitti_folder, tmp_path):
    folder, extra, compared = CASES[adapter]
    checkpoint = hash_checkpoint(folder, tmp_path)
    out = tmp_path / "pred"
    argv = ["predict", "--adapter", adapter, "--checkpoint", checkpoint, "--data", str(kitti_folder)]
    assert main([*argv, "--out", str(out), "--format", "npz", "--threads", "2", *extra]) == 0

    arrays = dict(np.load(out / "000139_10.npz"))
    assert set(arrays) == PRODUCED.get(adapter, {"flow"})
    golden = np.load(variant_dir(folder) / "golden.npz")
    for name, official in compared.items():
        expected = golden[official][0]
        expected = expected.transpose(1, 2, 0) if name == "flow" else expected[0]
        assert compare_to_golden(f"{adapter}/{name}", arrays[name], expected) == []
    info = json.loads((out / "prediction_info.json").read_text())
    assert info["adapter"]["adapter"] == adapter
    assert info["adapter"]["checkpoint"]["layout"] == "official"
    assert info["adapter"]["checkpoint"]["path"] == checkpoint
    assert info["frames"] == ["000139"]


def test_predict_with_a_checkpoint_of_the_wrong_variant_exits_2(kitti_folder, tmp_path, capsys):
    checkpoint = hash_checkpoint("MonoDepth_CamConv", tmp_path)
    argv = ["predict", "--adapter", "monodepth-resnet18", "--checkpoint", checkpoint]
    assert main([*argv, "--data", str(kitti_folder), "--out", str(tmp_path / "pred"), "--format", "npz"]) == 2
    error = capsys.readouterr().err
    assert (
        "does not fit MonoDepthModel" in error
        and "upconv6.conv1.conv_base.weight has shape 512x518x3x3" in error
    )
    assert not (tmp_path / "pred").exists()
