"""Decode time of the suite's KITTI PNG readers on the real 16-bit PNGs of ``../shared/kitti``, against cv2.

Three groups of files, each decoded from memory (no disk in the timing):

* ``as_found``: every real 16-bit PNG as stored (GT maps written by the devkit's png++, predictions of
  several writers: mostly adaptive filters, so mostly OpenCV's work);
* ``opencv_written``: the same images re-encoded by ``cv2.imencode`` (what this suite and cv2-based
  methods write: the fast path);
* ``ground_truth``: the GT maps read as the scorer reads GT (``fast=False``).

For each group: the median over ``--repeat`` rounds of the summed per-file time of the suite's reader and of
``cv2.imdecode(IMREAD_UNCHANGED)``, interleaved file by file, and their ratio. Prints one JSON object.
To compare two versions of the code, run this script alternately under each (e.g. ``PYTHONPATH`` pointing at
an exported older ``metrics/``) and compare the ``suite_ms`` figures. Run:
``python -m monosf.bench.perf.benchmarks.png_decode [--repeat 15]``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import cv2
import numpy as np
from monosf.metrics.io import kitti_png

KITTI = Path(__file__).resolve().parents[3].parent / "shared" / "kitti"


def _files() -> dict[str, list[tuple[str, bytes, bool]]]:
    """(name, bytes, is_flow) of each group."""
    groups: dict[str, list[tuple[str, bytes, bool]]] = {
        "as_found": [],
        "opencv_written": [],
        "ground_truth": [],
    }
    for path in sorted(KITTI.rglob("*.png")):
        data = path.read_bytes()
        image = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
        if image is None or image.dtype != np.uint16:
            continue
        is_flow = image.ndim == 3
        name = str(path.relative_to(KITTI))
        groups["as_found"].append((name, data, is_flow))
        groups["opencv_written"].append((name, cv2.imencode(".png", image)[1].tobytes(), is_flow))
        if "predictions" not in name and not name.endswith("_est.png"):
            groups["ground_truth"].append((name, data, is_flow))
    return groups


def _suite_reader(group: str, is_flow: bool):
    if group == "ground_truth":
        return (
            (lambda d: kitti_png.read_flow_raw(d, fast=False))
            if is_flow
            else (lambda d: kitti_png.read_disparity_raw(d, fast=False))
        )
    return kitti_png.read_flow_rgb if is_flow else kitti_png.read_disparity_raw


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=15)
    args = parser.parse_args()
    cv2.setNumThreads(1)
    report = {}
    for group, files in _files().items():
        suite_rounds, cv_rounds = [], []
        for _ in range(args.repeat):
            suite_s = cv_s = 0.0
            for _name, data, is_flow in files:
                read = _suite_reader(group, is_flow)
                start = time.perf_counter()
                read(data)
                suite_s += time.perf_counter() - start
                start = time.perf_counter()
                cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
                cv_s += time.perf_counter() - start
            suite_rounds.append(suite_s)
            cv_rounds.append(cv_s)
        suite, cv = statistics.median(suite_rounds), statistics.median(cv_rounds)
        report[group] = {
            "files": len(files),
            "suite_ms": round(1e3 * suite, 2),
            "cv2_ms": round(1e3 * cv, 2),
            "suite_over_cv2": round(suite / cv, 3),
        }
    print(json.dumps(report, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
