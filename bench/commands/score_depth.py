"""``monosf score-depth``: monocular depth errors under a named, explicit protocol."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from metrics.depth import DepthProtocol
    from metrics.depth_scoring import DepthResult

NAME = "score-depth"
HELP = (
    "score depth predictions against GT depth (Eigen / KITTI 2015 protocols); writes metrics.json and tables"
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "gt",
        metavar="GT",
        help="gt_depths.npz, a folder of <id>.npy depth maps, or (kitti-2015) a KITTI 2015 training folder",
    )
    parser.add_argument(
        "pred",
        metavar="PRED",
        help="folder of <id>.npy depth (m), disp_0/<id>.png disparities (px), or <id>_10.npz",
    )
    parser.add_argument("--protocol", required=True, choices=("eigen", "eigen-selfmonosf", "kitti-2015"))
    parser.add_argument("--out", required=True, help="output folder (written atomically)")
    parser.add_argument(
        "--split", help="split file naming the GT frames (required for a gt_depths.npz without frame ids)"
    )
    parser.add_argument(
        "--calib",
        help="KITTI raw root or folder of calib_cam_to_cam_<date>.txt (fx for disparity predictions)",
    )
    parser.add_argument("--pred-format", choices=("auto", "npy", "png", "npz"), default="auto")
    parser.add_argument("--crop", choices=("garg", "eigen", "none"), help="override the protocol's crop")
    parser.add_argument("--min-depth", type=float, help="override the GT range / clamp minimum (m)")
    parser.add_argument("--max-depth", type=float, help="override the GT range / clamp maximum (m)")
    parser.add_argument(
        "--median-scaling",
        action="store_true",
        default=None,
        help="scale each prediction by median(gt) / median(pred)",
    )
    parser.add_argument("--no-median-scaling", dest="median_scaling", action="store_false")
    parser.add_argument(
        "--scale",
        type=float,
        help="fixed factor applied to predicted depth (e.g. 5.4); turns median scaling off unless --median-scaling",
    )
    parser.add_argument(
        "--baseline", type=float, help="stereo baseline in m for disparity <-> depth (default 0.54)"
    )
    parser.add_argument(
        "--gt-depth-axis", choices=("lidar-x", "camera-z"), help="declare the GT's depth axis"
    )
    parser.add_argument(
        "--gt-disparity", choices=("disp_occ_0", "disp_noc_0"), help="kitti-2015: GT disparity folder"
    )
    parser.add_argument("--label", help="row label in the tables (default: the PRED folder name)")


def _protocol(args: argparse.Namespace) -> DepthProtocol:
    from metrics.depth import get_protocol

    changes = {
        name: value
        for name, value in (
            ("crop", args.crop),
            ("min_depth", args.min_depth),
            ("max_depth", args.max_depth),
            ("median_scaling", args.median_scaling),
            ("scale", args.scale),
            ("baseline", args.baseline),
            ("gt_depth_axis", args.gt_depth_axis),
            ("gt_disparity", args.gt_disparity),
        )
        if value is not None
    }
    if args.scale is not None and args.median_scaling is None:
        changes["median_scaling"] = False
    protocol = get_protocol(args.protocol)
    if args.gt_disparity is not None and protocol.gt_disparity is None:
        from metrics.errors import InputError

        raise InputError(f"--gt-disparity: protocol {protocol.name} does not use GT disparity")
    return protocol.vary(**changes) if changes else protocol


def _per_frame_csv(result: DepthResult) -> str:
    from metrics.depth import METRIC_NAMES

    lines = [",".join(("frame", "pixels", "scale_ratio") + METRIC_NAMES)]
    for score in result.frames:
        ratio = "" if score.scale_ratio is None else repr(score.scale_ratio)
        lines.append(
            ",".join(
                [score.frame_id, str(score.pixels), ratio] + [repr(score.errors[m]) for m in METRIC_NAMES]
            )
        )
    return "\n".join(lines) + "\n"


def run(args: argparse.Namespace) -> int:
    import json
    from pathlib import Path

    from bench.atomic import atomic_output_dir
    from bench.depth_merge import LEGACY_LAYOUT
    from bench.output_paths import claim_output_dir
    from bench.progress import progress
    from bench.provenance import digest_of_hashes, environment, sha256_file
    from metrics.depth_inputs import open_ground_truth, open_predictions
    from metrics.depth_scoring import score_depth_sets
    from metrics.splits import read_split
    from reports.depth_table import render_latex, render_markdown

    protocol = _protocol(args)
    inputs = [("GT", args.gt), ("PRED", args.pred), ("--split", args.split), ("--calib", args.calib)]
    claim = claim_output_dir(args.out, "monosf score-depth", inputs, legacy=LEGACY_LAYOUT)
    split = read_split(args.split) if args.split else None
    gt = open_ground_truth(args.gt, protocol, split, args.calib)
    predictions = open_predictions(args.pred, args.pred_format)
    result = score_depth_sets(gt, predictions, protocol, lambda ids: progress(ids, label="score-depth"))

    arguments = {k: v for k, v in vars(args).items() if not k.startswith("_")}
    document = {
        "schema": "monosf-bench/depth/1",
        "kind": "depth",
        "protocol": protocol.card(),
        "protocol_summary": protocol.summary(),
        "metrics": result.metrics,
        "frames": [s.frame_id for s in result.frames],
        "pixels": int(sum(s.pixels for s in result.frames)),
        "scale_ratios": result.scale_ratios(),
        "provenance": {
            "gt": {
                "path": str(Path(args.gt).resolve()),
                "kind": gt.kind,
                "digest": digest_of_hashes(gt.hashes),
                "files": dict(sorted(gt.hashes.items())),
            },
            "predictions": {
                "path": str(Path(args.pred).resolve()),
                "kind": predictions.kind,
                "digest": digest_of_hashes(predictions.hashes),
                "files": dict(sorted(predictions.hashes.items())),
            },
            "split": None
            if not args.split
            else {"path": str(Path(args.split).resolve()), "sha256": sha256_file(args.split)},
            "arguments": arguments,
            "environment": environment(),
        },
    }
    label = args.label or Path(args.pred).resolve().name
    markdown = render_markdown(document, label)
    with atomic_output_dir(claim) as staging:
        (staging / "metrics.json").write_text(json.dumps(document, indent=2) + "\n")
        (staging / "per_frame.csv").write_text(_per_frame_csv(result))
        (staging / "table.md").write_text(markdown)
        (staging / "table.tex").write_text(render_latex(document, label))
    print(markdown, end="")
    return 0
