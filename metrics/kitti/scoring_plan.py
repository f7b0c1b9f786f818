"""What scoring a frame needs from its ground truth alone, worked out once per GT frame.

:func:`monosf.metrics.kitti.scene_flow.score_frame` looks up the prediction at each GT map's pixels. Everything about those
pixels that does not depend on the prediction is computed here, once, and kept in the GT cache with the
maps, so re-scoring costs only the prediction-dependent work:

* which pixels are foreground (obj_map > 0), per map;
* where each noc pixel sits in its occ map (KITTI's noc pixels are a subset of the occ ones), and whether
  the two maps agree there, in which case a noc pixel's outlier status *is* its occ pixel's;
* for scene flow, which D1 pixels also have D2 and Fl ground truth, and where they sit in those maps.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from monosf.metrics.kitti.frame_data import FrameGroundTruth

METRIC_MAPS = {"D1": "disp_{}_0", "D2": "disp_{}_1", "Fl": "flow_{}"}
KINDS = ("occ", "noc")


@dataclass
class MapPlan:
    """One metric's GT pixels (occ or noc): foreground bits and, for noc, positions in the occ map."""

    foreground: np.ndarray  # bool per GT pixel
    in_occ: np.ndarray | None = None  # noc only: int32 positions in the occ map, None if not a subset
    same_as_occ: bool = False  # noc only: values equal the occ map's at those positions


@dataclass
class SceneFlowPlan:
    """D1's pixels (of one GT kind) that also have D2 and Fl ground truth."""

    keep: np.ndarray | None  # bool per D1 pixel; None: all of them
    d2_positions: np.ndarray | None  # int32: where each kept pixel sits in D2's map; None: same pixels
    fl_positions: np.ndarray | None  # int32: ... and in Fl's map (KITTI's three occ maps share pixels)


@dataclass
class ScoringPlan:
    maps: dict[tuple[str, str], MapPlan]  # (metric, kind) -> plan
    scene_flow: dict[str, SceneFlowPlan]  # kind -> plan


def positions_in(superset: np.ndarray, index: np.ndarray, size: int) -> tuple[np.ndarray, np.ndarray]:
    """For flat pixel indices ``index``: (found, position in ``superset``) — positions valid where found."""
    lookup = np.full(size, -1, dtype=np.int32)
    lookup[superset] = np.arange(superset.size, dtype=np.int32)
    positions = lookup[index]
    return positions >= 0, positions


def plan_for(gt: FrameGroundTruth) -> ScoringPlan:
    """The :class:`ScoringPlan` of one GT frame."""
    size = gt.shape[0] * gt.shape[1]
    maps: dict[tuple[str, str], MapPlan] = {}
    for metric, pattern in METRIC_MAPS.items():
        occ = gt.maps[pattern.format("occ")]
        noc = gt.maps[pattern.format("noc")]
        maps[metric, "occ"] = MapPlan(gt.foreground(occ.index))
        found, positions = positions_in(occ.index, noc.index, size)
        if found.all():
            same = bool(np.array_equal(noc.values, occ.values[positions]))
            maps[metric, "noc"] = MapPlan(maps[metric, "occ"].foreground[positions], positions, same)
        else:
            maps[metric, "noc"] = MapPlan(gt.foreground(noc.index))
    scene_flow = {}
    for kind in KINDS:
        d1 = gt.maps[METRIC_MAPS["D1"].format(kind)].index
        d2 = gt.maps[METRIC_MAPS["D2"].format(kind)].index
        fl = gt.maps[METRIC_MAPS["Fl"].format(kind)].index
        if np.array_equal(d1, d2) and np.array_equal(d1, fl):
            scene_flow[kind] = SceneFlowPlan(None, None, None)
            continue
        in_d2, d2_positions = positions_in(d2, d1, size)
        in_fl, fl_positions = positions_in(fl, d1, size)
        keep = in_d2 & in_fl
        scene_flow[kind] = SceneFlowPlan(keep, d2_positions[keep], fl_positions[keep])
    return ScoringPlan(maps, scene_flow)


def plan_of(gt: FrameGroundTruth) -> ScoringPlan:
    """``gt``'s plan, worked out on first use and kept on ``gt`` (the GT cache stores it too)."""
    if gt.plan is None:
        gt.plan = plan_for(gt)
    return gt.plan
