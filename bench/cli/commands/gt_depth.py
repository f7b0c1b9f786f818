"""``monosf gt-depth``: GT depth maps from KITTI raw Velodyne scans, as monodepth2's ``export_gt_depth.py``."""

from __future__ import annotations

import argparse

NAME = "gt-depth"
HELP = "project KITTI raw velodyne scans of a split into a gt_depths.npz that monodepth2's evaluation loads"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "raw_root",
        metavar="RAW_ROOT",
        help="KITTI raw root: <date>/calib_*.txt, <date>/<drive>/velodyne_points/data/",
    )
    parser.add_argument(
        "--split", required=True, help="split file (<date>/<drive> <frame> l|r, or image paths)"
    )
    parser.add_argument("--out", required=True, help="output .npz (written atomically)")
    parser.add_argument(
        "--depth-axis",
        choices=("lidar-x", "camera-z"),
        default="lidar-x",
        help="depth written per point: lidar x (monodepth2's export, default) or camera z (Self-Mono-SF's GT)",
    )


def run(args: argparse.Namespace) -> int:
    from monosf.bench.results.depth_folder import write_gt_depths

    shapes = write_gt_depths(args.raw_root, args.split, args.out, args.depth_axis)
    sizes = sorted(set(shapes))
    print(
        f"wrote {len(shapes)} GT depth map(s) ({args.depth_axis}; sizes {', '.join(f'{h}x{w}' for h, w in sizes)}) to {args.out}"
    )
    return 0
