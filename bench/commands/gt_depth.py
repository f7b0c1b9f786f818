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
    import io

    from bench.atomic import atomic_write_bytes
    from bench.output_paths import claim_output_file
    from bench.progress import progress
    from metrics import calib
    from metrics.gt_depths_file import is_suite_export, save_gt_depths
    from metrics.kitti_raw import date_calib_path
    from metrics.splits import read_split
    from metrics.velodyne import velodyne_depth_map

    inputs = [("RAW_ROOT", args.raw_root), ("--split", args.split)]
    claim = claim_output_file(args.out, "monosf gt-depth", inputs, is_own=is_suite_export)
    frames = read_split(args.split)
    maps, fx = [], []
    for frame in progress(frames, label="gt-depth"):
        cam_to_cam = date_calib_path(args.raw_root, frame.date, "calib_cam_to_cam")
        velo_to_cam = date_calib_path(args.raw_root, frame.date, "calib_velo_to_cam")
        # monodepth2 always projects into camera 2; a right-camera ("r") frame uses camera 3 here.
        maps.append(
            velodyne_depth_map(
                frame.velodyne_path(args.raw_root), cam_to_cam, velo_to_cam, args.depth_axis, frame.camera
            )
        )
        fx.append(calib.focal_length(cam_to_cam, frame.camera))
    buffer = io.BytesIO()
    save_gt_depths(buffer, maps, [f.frame_id for f in frames], args.depth_axis, fx)
    atomic_write_bytes(claim, buffer.getvalue())
    sizes = sorted({m.shape for m in maps})
    print(
        f"wrote {len(maps)} GT depth map(s) ({args.depth_axis}; sizes {', '.join(f'{h}x{w}' for h, w in sizes)}) to {args.out}"
    )
    return 0
