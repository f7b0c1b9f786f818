"""Registry entries of the weight-free baselines (added to :data:`monosf.adapters.catalog.BUILTIN`)."""

from __future__ import annotations

from monosf.adapters.registry import AdapterSpec

_FLOW_OPTIONS = {
    "flow": "dis; optical flow method: dis or farneback",
    "dis_preset": "medium; DIS preset: ultrafast, fast or medium",
}

SPECS: list[AdapterSpec] = [
    AdapterSpec(
        name="opencv-stereo",
        kind="model",
        task="scene-flow",
        description=(
            "STEREO baseline (sees image_3): OpenCV SGBM disparity at t and t+1, DIS flow, "
            "D2 = SGBM(t+1) sampled through the flow. Not comparable to monocular methods."
        ),
        factory="monosf.adapters.baselines.opencv_stereo:OpenCVStereo",
        options={
            "num_disparities": "auto; SGBM search range, multiple of 16 (auto = 16*ceil(128*W/1242/16))",
            "block_size": "5; SGBM block size (odd)",
            **_FLOW_OPTIONS,
        },
        inputs="stereo",
    ),
    AdapterSpec(
        name="opencv-flow",
        kind="model",
        task="flow",
        description="Monocular optical-flow baseline: OpenCV DIS flow on the left images (Fl only).",
        factory="monosf.adapters.baselines.opencv_flow:OpenCVFlow",
        options=dict(_FLOW_OPTIONS),
    ),
    AdapterSpec(
        name="zero-flow",
        kind="model",
        task="flow",
        description="Trivial floor: optical flow 0 at every pixel (Fl only).",
        factory="monosf.adapters.baselines.zero_flow:ZeroFlow",
    ),
    AdapterSpec(
        name="constant-disparity",
        kind="model",
        task="depth",
        description=(
            "Trivial floor: disp_0 = disp_1 = one constant, given or the median GT disparity of a fitting set "
            "(D1, D2; no flow)."
        ),
        factory="monosf.adapters.baselines.constant_disparity:ConstantDisparity",
        options={
            "value": "none; the constant disparity in px",
            "fit_gt": "none; GT folder whose pooled disp_occ_0 median is the constant (fitting recorded)",
        },
    ),
]
