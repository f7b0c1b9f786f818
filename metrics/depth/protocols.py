"""Monocular depth errors and the named evaluation protocols (``eigen``, ``eigen-selfmonosf``, ``kitti-2015``).

Per image, over the N evaluated pixels (gt, pred in metres, after masking, scaling and clamping):

    abs_rel  = mean(|gt − pred| / gt)
    sq_rel   = mean((gt − pred)² / gt)
    rmse     = sqrt(mean((gt − pred)²))
    rmse_log = sqrt(mean((log gt − log pred)²))
    a_i      = mean(max(gt / pred, pred / gt) < 1.25^i),   i = 1, 2, 3

The reported value of each metric is the mean over images of the per-image values. Arithmetic is float64,
except that a protocol whose official code decides the δ thresholds in float32 (``thresholds =
"float32-torch"``: Self-Mono-SF's ``compute_errors`` in torch) decides them as that code does, on the float32
depths it computes (:func:`torch_float32_depths`); exact ties (ratios of KITTI's 1/256-px disparities) fall
the same way. The other errors stay float64: they agree with the official float32 values to ~1e-7.

A protocol (:class:`DepthProtocol`) fixes every choice that changes these numbers: where the GT comes from,
which GT pixels count, the crop, the depth range, median or fixed scaling, how a prediction at another
resolution is resized, and the stereo baseline used to turn disparity into depth. Its :meth:`card` is
written into every result.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from monosf.metrics.depth.resize import resize_cv2_linear, sample_align_corners
from monosf.metrics.depth.velodyne import DEPTH_AXES
from monosf.metrics.errors import InputError

METRIC_NAMES = ("abs_rel", "sq_rel", "rmse", "rmse_log", "a1", "a2", "a3")

# (top, bottom, left, right) as fractions of (H, H, W, W); the box is [int32(top·H), int32(bottom·H)) x
# [int32(left·W), int32(right·W)), truncating toward zero as numpy's astype(np.int32) does.
CROPS: dict[str, tuple[float, float, float, float] | None] = {
    "garg": (0.40810811, 0.99189189, 0.03594771, 0.96405229),
    "eigen": (0.3324324, 0.91351351, 0.03594771, 0.96405229),
    "none": None,
}
RESIZES = ("cv2-linear", "align-corners")
GT_MASKS = ("range", "positive")
GT_SOURCES = ("velodyne", "kitti-2015-disparity")
PREDICTION_KINDS = ("depth", "disparity")
THRESHOLDS = ("float64", "float32-torch")


def depth_errors(gt: np.ndarray, pred: np.ndarray) -> dict[str, float]:
    """The seven errors (module docstring) of matching 1-D arrays of positive GT and predicted depths."""
    gt = np.asarray(gt, dtype=np.float64)
    pred = np.asarray(pred, dtype=np.float64)
    if gt.ndim != 1 or gt.shape != pred.shape:
        raise InputError(
            f"depth errors: need two 1-D arrays of equal length, got {gt.shape} and {pred.shape}"
        )
    if gt.size == 0:
        raise InputError("depth errors: no pixels to evaluate")
    if not (np.all(gt > 0) and np.all(pred > 0) and np.all(np.isfinite(gt)) and np.all(np.isfinite(pred))):
        raise InputError("depth errors: depths must be finite and positive")
    diff = gt - pred
    squared = diff * diff
    return {
        "abs_rel": float(np.mean(np.abs(diff) / gt)),
        "sq_rel": float(np.mean(squared / gt)),
        "rmse": float(np.sqrt(np.mean(squared))),
        "rmse_log": float(np.sqrt(np.mean((np.log(gt) - np.log(pred)) ** 2))),
        **threshold_accuracies(gt, pred),
    }


def threshold_accuracies(gt: np.ndarray, pred: np.ndarray) -> dict[str, float]:
    """``a_i = mean(max(gt / pred, pred / gt) < 1.25^i)``, decided in the arrays' float type (float32 arrays:
    float32 ratios against float32 thresholds, as torch compares a float32 tensor with a Python float)."""
    ratio = np.maximum(gt / pred, pred / gt)
    return {f"a{i}": float(np.mean(ratio < ratio.dtype.type(1.25**i))) for i in (1, 2, 3)}


def torch_float32_depths(
    gt: np.ndarray,
    pred: np.ndarray,
    protocol: DepthProtocol,
    fx: float | None,
    pred_from_disparity: bool,
) -> tuple[np.ndarray, np.ndarray]:
    """The float32 (gt, pred) depths Self-Mono-SF's evaluation compares, from this suite's float64 ones.

    The official code computes ``depth = k * 0.54 / disp`` in float32 (``_disp2depth_kitti_K``: k = float32
    fx, ``k * 0.54`` rounded first; a zero disparity divides by 1) and clamps in float32. A float64 depth
    ``fx * baseline / d`` of this suite gives its disparity back exactly (``float32(fx * baseline / depth)``
    for a float32 ``d``; infinite depth = disparity 0), so that chain is replayed for the KITTI 2015 GT and for
    a disparity prediction that was not rescaled. Anything else (velodyne GT, depth predictions, median
    or fixed scaling) is rounded to float32 as it is.

    Args:
        gt: GT depths (float64) at the evaluated pixels.
        pred: predicted depths (float64) before scaling and clamping when ``pred_from_disparity``, else
            after both.
        fx: the frame's focal length (None: no chain for the GT).
        pred_from_disparity: ``pred`` is ``fx * baseline / disparity`` and is neither scaled nor clamped.
    """
    k = np.float32(np.float32(fx if fx is not None else 0.0) * np.float32(protocol.baseline))
    numerator = (fx or 0.0) * protocol.baseline

    def from_disparity(depth: np.ndarray) -> np.ndarray:
        with np.errstate(divide="ignore"):
            disparity = np.where(np.isinf(depth), 0.0, numerator / depth).astype(np.float32)
        return k / np.where(disparity > 0, disparity, np.float32(1.0))

    if protocol.gt_source == "kitti-2015-disparity" and fx is not None:
        gt32 = from_disparity(gt)
    else:
        gt32 = gt.astype(np.float32)
    if pred_from_disparity and fx is not None:
        pred32 = np.clip(from_disparity(pred), np.float32(protocol.min_depth), np.float32(protocol.max_depth))
    else:
        pred32 = pred.astype(np.float32)
    return gt32, pred32


def mean_errors(per_image: Sequence[dict[str, float]]) -> dict[str, float]:
    """The mean over images of each of the seven per-image errors."""
    if not per_image:
        raise InputError("depth errors: no images to average")
    return {name: float(np.mean([errors[name] for errors in per_image])) for name in METRIC_NAMES}


def crop_box(height: int, width: int, crop: str) -> tuple[int, int, int, int]:
    """(row0, row1, col0, col1) of a named crop (see :data:`CROPS`) for an H x W image; ``none`` = whole image."""
    if crop not in CROPS:
        raise InputError(f"crop {crop!r}: choose from {', '.join(CROPS)}")
    fractions = CROPS[crop]
    if fractions is None:
        return 0, height, 0, width
    top, bottom, left, right = fractions
    box = np.array([top * height, bottom * height, left * width, right * width]).astype(np.int32)
    return int(box[0]), int(box[1]), int(box[2]), int(box[3])


def gt_depth_from_disparity(
    disparity: np.ndarray, valid: np.ndarray, fx: float, baseline: float
) -> np.ndarray:
    """GT depth ``fx · baseline / disparity`` (float64) where ``valid`` and disparity > 0, else 0."""
    disparity = np.asarray(disparity, dtype=np.float64)
    usable = np.asarray(valid, dtype=bool) & (disparity > 0)
    depth = np.zeros(disparity.shape, dtype=np.float64)
    depth[usable] = fx * baseline / disparity[usable]
    return depth


@dataclass(frozen=True)
class DepthProtocol:
    """Every parameter of a depth evaluation; :meth:`card` serialises them into results.

    Steps for one frame, with (H, W) the GT size:

    1. GT pixels: ``min_depth < gt < max_depth`` (``gt_mask="range"``) or ``gt > 0`` ("positive"), inside
       :func:`crop_box` of ``crop``.
    2. Prediction at those pixels. Both resize rules interpolate a quantity proportional to inverse depth:
       a depth prediction ``D`` is resized as ``1 / D`` and inverted back; a disparity prediction ``d``
       (pixels at its own width w) is resized as ``d / w`` and becomes ``d' = (d / w)_resized · W`` pixels,
       then depth = ``fx · baseline / d'`` (d' ≤ 0 counts as infinitely far). ``resize`` is ``cv2-linear``
       (monodepth2) or ``align-corners`` (Self-Mono-SF), see :mod:`monosf.metrics.depth.resize`. A prediction at the GT
       size is used as it is.
    3. ``pred ·= scale``; then, with ``median_scaling``, ``pred ·= median(gt) / median(pred)`` over the pixels.
    4. Clamp pred to [min_depth, max_depth]; compute :func:`depth_errors`.
    """

    name: str
    description: str
    gt_source: str  # velodyne (gt_depths.npz / per-frame npy) | kitti-2015-disparity
    gt_depth_axis: str  # the depth the GT measures: lidar-x | camera-z
    gt_disparity: str | None  # kitti-2015: the GT disparity folder (disp_occ_0)
    gt_mask: str  # range | positive
    crop: str  # garg | eigen | none
    min_depth: float
    max_depth: float
    median_scaling: bool
    scale: float
    resize: str  # cv2-linear | align-corners
    baseline: float  # metres, for disparity <-> depth
    focal: str  # where fx comes from
    thresholds: str = "float64"  # float64 | float32-torch: the arithmetic deciding the δ thresholds
    modified: tuple[str, ...] = ()  # parameters changed from the named protocol

    def __post_init__(self) -> None:
        checks = (
            (self.gt_source in GT_SOURCES, f"gt_source {self.gt_source!r}: choose from {', '.join(GT_SOURCES)}"),
            (self.gt_depth_axis in DEPTH_AXES, f"gt_depth_axis {self.gt_depth_axis!r}: choose from {', '.join(DEPTH_AXES)}"),
            (self.gt_mask in GT_MASKS, f"gt_mask {self.gt_mask!r}: choose from {', '.join(GT_MASKS)}"),
            (self.crop in CROPS, f"crop {self.crop!r}: choose from {', '.join(CROPS)}"),
            (self.resize in RESIZES, f"resize {self.resize!r}: choose from {', '.join(RESIZES)}"),
            (self.thresholds in THRESHOLDS, f"thresholds {self.thresholds!r}: choose from {', '.join(THRESHOLDS)}"),
            (0 < self.min_depth < self.max_depth, f"depth range: need 0 < min_depth ({self.min_depth}) < max_depth ({self.max_depth})"),
            (np.isfinite(self.max_depth), f"max_depth {self.max_depth} must be finite"),
            (self.scale > 0 and np.isfinite(self.scale), f"scale {self.scale} must be a positive number"),
            (self.baseline > 0 and np.isfinite(self.baseline), f"baseline {self.baseline} must be a positive number"),
        )  # fmt: skip
        for ok, message in checks:
            if not ok:
                raise InputError(f"protocol {self.name}: {message}")

    def card(self) -> dict:
        """All parameters as a JSON-ready dict."""
        card = dataclasses.asdict(self)
        card["modified"] = list(self.modified)
        return card

    def vary(self, **changes) -> DepthProtocol:
        """A copy with some parameters changed; ``modified`` lists those that differ from the named protocol."""
        variable = {f.name for f in dataclasses.fields(self)} - {"name", "modified"}
        unknown = sorted(set(changes) - variable)
        if unknown:
            raise InputError(f"protocol {self.name}: cannot vary {', '.join(unknown)}")
        varied = dataclasses.replace(self, **changes)
        base = PROTOCOLS.get(self.name)
        modified = tuple(
            f.name
            for f in dataclasses.fields(varied)
            if base is not None and f.name != "modified" and getattr(varied, f.name) != getattr(base, f.name)
        )
        return dataclasses.replace(varied, modified=modified)

    def summary(self) -> str:
        """One line naming the choices, for table captions."""
        mask = f"{self.min_depth:g} < gt < {self.max_depth:g} m" if self.gt_mask == "range" else "gt > 0"
        scaling = "median scaling" if self.median_scaling else "no median scaling"
        if self.scale != 1:
            scaling += f", scale {self.scale:g}"
        gt = f"GT {self.gt_source} ({self.gt_depth_axis}" + (
            f", {self.gt_disparity})" if self.gt_disparity else ")"
        )
        text = (
            f"{self.name}: {gt}, {mask}, crop {self.crop}, {scaling}, "
            f"pred clamped to [{self.min_depth:g}, {self.max_depth:g}] m, {self.resize} resize, baseline {self.baseline:g} m"
        )
        return text + (f" (modified: {', '.join(self.modified)})" if self.modified else "")


EIGEN = DepthProtocol(
    name="eigen",
    description=(
        "monodepth2 evaluate_depth.py on the Eigen test split: GT from velodyne (export_gt_depth.py, lidar x), "
        "inverse depth resized with cv2 INTER_LINEAR, 1e-3 < gt < 80 inside the Garg crop, per-image median "
        "scaling (monocular default; fixed scale 5.4 and no median scaling for its stereo models), clamp after scaling"
    ),
    gt_source="velodyne",
    gt_depth_axis="lidar-x",
    gt_disparity=None,
    gt_mask="range",
    crop="garg",
    min_depth=1e-3,
    max_depth=80.0,
    median_scaling=True,
    scale=1.0,
    resize="cv2-linear",
    baseline=0.54,
    focal="P_rect_02[0,0] of the date's calib_cam_to_cam (disparity predictions only)",
)

EIGEN_SELFMONOSF = DepthProtocol(
    name="eigen-selfmonosf",
    description=(
        "Self-Mono-SF Eval_MonoDepth_Eigen: GT from velodyne with camera-z depth, width-normalised disparity "
        "resized bilinearly with align_corners=True and multiplied by the GT width, depth = fx * 0.54 / disparity, "
        "1e-3 < gt < 80, no crop, no median scaling, prediction clamped to [1e-3, 80]"
    ),
    gt_source="velodyne",
    gt_depth_axis="camera-z",
    gt_disparity=None,
    gt_mask="range",
    crop="none",
    min_depth=1e-3,
    max_depth=80.0,
    median_scaling=False,
    scale=1.0,
    resize="align-corners",
    baseline=0.54,
    focal="P_rect_02[0,0] of the date's calib_cam_to_cam (disparity predictions only)",
    thresholds="float32-torch",
)

KITTI_2015 = DepthProtocol(
    name="kitti-2015",
    description=(
        "Self-Mono-SF Table 6 'KITTI split' on the KITTI 2015 training frames: GT depth = fx * 0.54 / disp_occ_0 "
        "where disp_occ_0 > 0, fx from the frame's calibration, no GT cap, no crop, no median scaling, "
        "align_corners bilinear resize of width-normalised disparity, prediction clamped to [1e-3, 80]"
    ),
    gt_source="kitti-2015-disparity",
    gt_depth_axis="camera-z",
    gt_disparity="disp_occ_0",
    gt_mask="positive",
    crop="none",
    min_depth=1e-3,
    max_depth=80.0,
    median_scaling=False,
    scale=1.0,
    resize="align-corners",
    baseline=0.54,
    focal="P_rect_02[0,0] of calib_cam_to_cam/<id>.txt",
    thresholds="float32-torch",
)

PROTOCOLS: dict[str, DepthProtocol] = {p.name: p for p in (EIGEN, EIGEN_SELFMONOSF, KITTI_2015)}


def get_protocol(name: str) -> DepthProtocol:
    """A named protocol."""
    if name not in PROTOCOLS:
        raise InputError(f"depth protocol {name!r}: choose from {', '.join(PROTOCOLS)}")
    return PROTOCOLS[name]


@dataclass(frozen=True)
class DepthPrediction:
    """A predicted map at its own resolution: depth in metres, or disparity in pixels of its own width."""

    values: np.ndarray
    kind: str = "depth"

    def __post_init__(self) -> None:
        if self.kind not in PREDICTION_KINDS:
            raise InputError(f"prediction kind {self.kind!r}: choose from {', '.join(PREDICTION_KINDS)}")
        if self.values.ndim != 2 or 0 in self.values.shape:
            raise InputError(f"prediction: expected a non-empty H x W map, got shape {self.values.shape}")


@dataclass(frozen=True)
class FrameScore:
    """The errors of one frame, with the number of pixels evaluated, the median-scaling ratio used, and
    ``holes``: evaluated pixels where a disparity prediction has no positive value (read as infinitely far,
    then clamped to ``max_depth``)."""

    frame_id: str
    errors: dict[str, float]
    pixels: int
    scale_ratio: float | None
    holes: int = 0


def _gt_mask(gt: np.ndarray, protocol: DepthProtocol) -> tuple[np.ndarray, tuple[int, int, int, int]]:
    """(mask of evaluated GT pixels inside the crop window, the crop box)."""
    box = crop_box(gt.shape[0], gt.shape[1], protocol.crop)
    window = gt[box[0] : box[1], box[2] : box[3]]
    if protocol.gt_mask == "range":
        return (window > protocol.min_depth) & (window < protocol.max_depth), box
    return window > 0, box


def evaluated_pixels(gt: np.ndarray, protocol: DepthProtocol) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(rows, cols, gt values) of the GT pixels the protocol evaluates (step 1), in row-major order."""
    if gt.ndim != 2:
        raise InputError(f"GT depth: expected an H x W map, got shape {gt.shape}")
    keep, (r0, r1, c0, c1) = _gt_mask(gt, protocol)
    rows, cols = np.nonzero(keep)
    return rows + r0, cols + c0, gt[r0:r1, c0:c1][keep].astype(np.float64)


def _positive_and_finite(values: np.ndarray) -> bool:
    # min and max propagate NaN, so two reductions check everything without temporaries
    return bool(np.min(values) > 0 and np.max(values) < np.inf)


def _sample(
    quantity: np.ndarray, size: tuple[int, int], rows: np.ndarray, cols: np.ndarray, resize: str
) -> np.ndarray:
    if resize == "cv2-linear":
        return resize_cv2_linear(quantity, size[0], size[1])[rows, cols].astype(np.float64)
    return sample_align_corners(quantity, size, rows, cols)


def prediction_depth_at(
    prediction: DepthPrediction,
    size: tuple[int, int],
    rows: np.ndarray,
    cols: np.ndarray,
    protocol: DepthProtocol,
    fx: float | None = None,
    name: str = "prediction",
) -> np.ndarray:
    """Predicted depth (float64, before scaling) at GT pixels (rows, cols) of a GT of ``size`` (step 2)."""
    values = prediction.values
    if prediction.kind == "depth":
        if not _positive_and_finite(values):
            raise InputError(f"{name}: depth predictions must be finite and > 0 everywhere")
        if values.shape == size:
            return values[rows, cols].astype(np.float64)
        return 1.0 / _sample(1.0 / values.astype(np.float64), size, rows, cols, protocol.resize)
    if fx is None:
        raise InputError(f"{name}: a disparity prediction needs the focal length fx (give the calibration)")
    if not np.all(np.isfinite(values)) or np.any(values < 0):
        raise InputError(f"{name}: disparity predictions must be finite and >= 0")
    if values.shape == size:
        disparity = values[rows, cols].astype(np.float64)
    else:
        normalised = values.astype(np.float64) / values.shape[1]
        disparity = _sample(normalised, size, rows, cols, protocol.resize) * size[1]
    with np.errstate(divide="ignore"):
        return np.where(disparity > 0, fx * protocol.baseline / disparity, np.inf)


def score_frame(
    gt: np.ndarray,
    prediction: DepthPrediction,
    protocol: DepthProtocol,
    fx: float | None = None,
    frame_id: str = "",
) -> FrameScore:
    """The errors of one frame under ``protocol`` (steps 1-4 of :class:`DepthProtocol`)."""
    name = frame_id or "frame"
    if gt.ndim != 2:
        raise InputError(f"{name}: GT depth must be an H x W map, got shape {gt.shape}")
    if prediction.kind == "depth" and prediction.values.shape == gt.shape:
        # The common case, with no resize: boolean indexing instead of pixel coordinates (same pixels, same order).
        if not _positive_and_finite(prediction.values):
            raise InputError(f"{name}: depth predictions must be finite and > 0 everywhere")
        keep, (r0, r1, c0, c1) = _gt_mask(gt, protocol)
        gt_values = gt[r0:r1, c0:c1][keep].astype(np.float64)
        pred = prediction.values[r0:r1, c0:c1][keep].astype(np.float64)
    else:
        rows, cols, gt_values = evaluated_pixels(gt, protocol)
        pred = prediction_depth_at(prediction, gt.shape, rows, cols, protocol, fx, name)
    if gt_values.size == 0:
        raise InputError(f"{name}: no GT pixels left after the {protocol.name} mask and crop")
    unscaled = pred
    pred = pred * protocol.scale
    ratio = None
    if protocol.median_scaling:
        ratio = float(np.median(gt_values) / np.median(pred))
        if not np.isfinite(ratio) or ratio <= 0:
            raise InputError(f"{name}: median scaling ratio {ratio} is not a positive number")
        pred = pred * ratio
    pred = np.clip(pred, protocol.min_depth, protocol.max_depth)
    errors = depth_errors(gt_values, pred)
    if protocol.thresholds == "float32-torch":
        chain = prediction.kind == "disparity" and protocol.scale == 1 and not protocol.median_scaling
        errors.update(
            threshold_accuracies(
                *torch_float32_depths(gt_values, unscaled if chain else pred, protocol, fx, chain)
            )
        )
    holes = int(np.count_nonzero(np.isinf(unscaled)))
    return FrameScore(frame_id, errors, int(gt_values.size), ratio, holes)
