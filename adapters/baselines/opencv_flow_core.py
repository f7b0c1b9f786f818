"""Dense optical flow with OpenCV (DIS or Farneback), shared by the OpenCV baselines.

Both methods run on the grey-level left images; the parameters are fixed here and reported by
:func:`flow_parameters` so a result can state exactly what produced it.
"""

from __future__ import annotations

import cv2
import numpy as np
from monosf.metrics.errors import InputError

DIS_PRESETS = {
    "ultrafast": cv2.DISOPTICAL_FLOW_PRESET_ULTRAFAST,
    "fast": cv2.DISOPTICAL_FLOW_PRESET_FAST,
    "medium": cv2.DISOPTICAL_FLOW_PRESET_MEDIUM,
}
METHODS = ("dis", "farneback")
# cv2.calcOpticalFlowFarneback(prev, next, None, pyr_scale, levels, winsize, iterations, poly_n, poly_sigma, flags)
FARNEBACK = {"pyr_scale": 0.5, "levels": 5, "winsize": 15, "iterations": 3, "poly_n": 7, "poly_sigma": 1.5}


def check_flow_options(method: str, dis_preset: str, adapter: str) -> None:
    """Raise InputError naming the adapter when ``method`` or ``dis_preset`` is unknown."""
    if method not in METHODS:
        raise InputError(f"adapter {adapter!r}: flow={method!r} unknown (choose from {', '.join(METHODS)})")
    if dis_preset not in DIS_PRESETS:
        raise InputError(
            f"adapter {adapter!r}: dis_preset={dis_preset!r} unknown (choose from {', '.join(DIS_PRESETS)})"
        )


def to_gray(image_rgb: np.ndarray) -> np.ndarray:
    """H x W x 3 uint8 RGB -> H x W uint8 grey (ITU-R 601 weights, as cv2.cvtColor)."""
    return cv2.cvtColor(np.ascontiguousarray(image_rgb), cv2.COLOR_RGB2GRAY)


def _dis(preset: str) -> cv2.DISOpticalFlow:
    dis = cv2.DISOpticalFlow_create(DIS_PRESETS[preset])
    # Spatial propagation and variational refinement on, as in every preset; stated for provenance.
    dis.setUseSpatialPropagation(True)
    return dis


def flow_parameters(method: str, dis_preset: str) -> dict:
    """Every parameter of the flow computation, for ``describe()``."""
    if method == "farneback":
        return {
            "method": "cv2.calcOpticalFlowFarneback",
            **FARNEBACK,
            "flags": 0,
            "input": "grey left images",
        }
    dis = _dis(dis_preset)
    return {
        "method": "cv2.DISOpticalFlow",
        "preset": dis_preset,
        "finest_scale": dis.getFinestScale(),
        "patch_size": dis.getPatchSize(),
        "patch_stride": dis.getPatchStride(),
        "gradient_descent_iterations": dis.getGradientDescentIterations(),
        "variational_refinement_iterations": dis.getVariationalRefinementIterations(),
        "variational_refinement_alpha": dis.getVariationalRefinementAlpha(),
        "variational_refinement_delta": dis.getVariationalRefinementDelta(),
        "variational_refinement_gamma": dis.getVariationalRefinementGamma(),
        "use_mean_normalization": dis.getUseMeanNormalization(),
        "use_spatial_propagation": dis.getUseSpatialPropagation(),
        "input": "grey left images",
    }


def optical_flow(
    image_t: np.ndarray, image_t1: np.ndarray, method: str = "dis", dis_preset: str = "medium"
) -> np.ndarray:
    """Flow t -> t+1 (H x W x 2 float32, [u, v] in px): ``image_t(x) ~ image_t1(x + flow(x))``."""
    gray_t, gray_t1 = to_gray(image_t), to_gray(image_t1)
    if method == "farneback":
        p = FARNEBACK
        flow = cv2.calcOpticalFlowFarneback(
            gray_t,
            gray_t1,
            None,
            p["pyr_scale"],
            p["levels"],
            p["winsize"],
            p["iterations"],
            p["poly_n"],
            p["poly_sigma"],
            0,
        )
    else:
        flow = _dis(dis_preset).calc(gray_t, gray_t1, None)
    return np.asarray(flow, dtype=np.float32)
