"""``monosf score``: score a KITTI-format prediction folder against KITTI 2015 ground truth."""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

from bench.options import positive_count

NAME = "score"
HELP = "score disp_0/ disp_1/ flow/ predictions (folder or .zip) against KITTI 2015 scene-flow ground truth"


def add_arguments(parser) -> None:
    parser.add_argument("gt_dir", metavar="GT_DIR", help="KITTI data_scene_flow/training-style folder")
    parser.add_argument("pred_dir", metavar="PRED_DIR", help="folder (or .zip) with disp_0/ disp_1/ flow/")
    parser.add_argument("--out", required=True, metavar="OUT_DIR", help="result folder (written atomically)")
    parser.add_argument("--frames", help="frame numbers, e.g. 0-99,150 (default: every GT frame)")
    parser.add_argument(
        "--workers", type=positive_count, default=1, help="processes decoding and scoring frames"
    )
    parser.add_argument("--protocol", choices=("devkit", "selfmonosf"), default="devkit")
    parser.add_argument(
        "--gt-cache", metavar="DIR", help="cache of decoded GT, keyed by the GT files' hashes"
    )
    parser.add_argument("--error-maps", action="store_true", help="also write error and colour images")
    parser.add_argument(
        "--quiet", action="store_true", help="do not print the summary table nor where the results are"
    )


@dataclass(frozen=True)
class ErrorMapWriter:
    """Runs in the scoring workers: writes a frame's error images into the staging folder."""

    directory: Path

    def __call__(self, frame_id, gt, pred) -> None:
        import numpy as np

        from metrics.interpolation import interpolate_background
        from reports import error_maps

        height, width = gt.shape

        def dense(name: str, channels: int = 1):
            sparse = gt.maps[name]
            values = np.zeros((height * width, channels), dtype=np.float32)
            valid = np.zeros(height * width, dtype=bool)
            values[sparse.index] = sparse.values.reshape(len(sparse.index), channels)
            valid[sparse.index] = True
            shape = (height, width) if channels == 1 else (height, width, channels)
            return values.reshape(shape), valid.reshape(height, width)

        name = f"{frame_id}_10.png"
        for folder, noc, occ in (
            ("disp_0", "disp_noc_0", "disp_occ_0"),
            ("disp_1", "disp_noc_1", "disp_occ_1"),
        ):
            if getattr(pred, folder) is None:
                continue
            prediction = getattr(pred, folder)
            values, valid = prediction.dense(), prediction.valid
            filled, filled_valid = interpolate_background(values, valid)
            filled[~filled_valid] = -1.0
            image = error_maps.disparity_error_image(filled, dense(noc)[0], dense(occ)[0])
            error_maps.write_rgb(self.directory / f"errors_{folder}" / name, image)
            shown = np.where(valid, values, np.nan)
            error_maps.write_rgb(
                self.directory / f"colour_{folder}" / name,
                error_maps.disparity_colour(shown, float(dense(occ)[0].max()) or None),
            )
        if pred.flow is not None:
            values, valid = pred.flow.dense(), pred.flow.valid
            filled, filled_valid = interpolate_background(values, valid)
            filled[~filled_valid] = 0.0
            gt_noc, valid_noc = dense("flow_noc", 2)
            gt_occ, valid_occ = dense("flow_occ", 2)
            image = error_maps.flow_error_image(filled, gt_noc, valid_noc, gt_occ, valid_occ)
            error_maps.write_rgb(self.directory / "errors_flow" / name, image)
            shown = np.where(valid[..., None], values, np.nan)
            error_maps.write_rgb(self.directory / "colour_flow" / name, error_maps.flow_colour(shown))


def _safe_to_fork(args) -> bool:
    """Whether scoring workers may be forked from this process: only a process started for this command,
    which has run nothing multi-threaded (the runner and tests call the command in-process, after models
    and OpenCV baselines whose thread pools would make forked children deadlock)."""
    import threading

    return (
        bool(getattr(args, "_own_process", False))
        and "torch" not in sys.modules
        and threading.active_count() == 1
    )


def run(args) -> int:
    from bench.atomic import atomic_output_dir
    from bench.frames import parse_frame_spec
    from bench.output_paths import check_cache_dir, claim_output_dir
    from bench.progress import ProgressBar
    from bench.score_outputs import LEGACY_LAYOUT, write_score
    from metrics.kitti_folder import score_folder
    from metrics.kitti_layout import PredictionSource, open_ground_truth
    from reports import kitti_table

    inputs = [("GT_DIR", args.gt_dir), ("PRED_DIR", args.pred_dir)]
    claim = claim_output_dir(
        args.out, "monosf score", [*inputs, ("--gt-cache", args.gt_cache)], legacy=LEGACY_LAYOUT
    )
    if args.gt_cache:
        check_cache_dir(args.gt_cache, "--gt-cache", inputs)
    gt = open_ground_truth(args.gt_dir)
    pred = PredictionSource(args.pred_dir)
    frames = parse_frame_spec(args.frames, list(gt.frame_ids))
    extra = pred.check_complete(frames)
    if extra and args.frames is None:
        print(f"note: {len(extra)} prediction frame(s) have no ground truth and are ignored", file=sys.stderr)
    if not gt.has_obj_map and args.protocol == "devkit":
        print(
            f"note: {gt.root}/obj_map/ missing: every pixel scored as background, fg reported as n/a",
            file=sys.stderr,
        )

    with atomic_output_dir(claim) as staging:
        hook = ErrorMapWriter(staging / "error_maps") if args.error_maps else None
        bar = ProgressBar(len(frames), label="score")
        score = score_folder(
            gt, pred, frames, protocol=args.protocol, workers=args.workers, gt_cache=args.gt_cache,
            on_frame=lambda _frame: bar.update(), frame_hook=hook, fork_workers=_safe_to_fork(args),
        )  # fmt: skip
        bar.close()
        sources = {"gt": str(Path(args.gt_dir).resolve()), "pred": str(Path(args.pred_dir).resolve())}
        document = write_score(staging, score, sources)
    if not args.quiet:  # the runner scores quietly into staging folders whose names mean nothing to a user
        print(kitti_table.to_text(document["metrics"], args.protocol), end="")
        print(f"results in {args.out}", file=sys.stderr)
    return 0
