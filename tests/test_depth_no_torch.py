"""The depth scoring path stays pure numpy + cv2: importing and running it never loads torch."""

from __future__ import annotations

import subprocess
import sys

from tests.conftest import REPO

MODULES = (
    "metrics.depth",
    "metrics.depth_inputs",
    "metrics.depth_scoring",
    "metrics.resize",
    "metrics.velodyne",
    "metrics.kitti_raw",
    "metrics.splits",
    "metrics.gt_depths_file",
    "metrics.prefetch",
    "bench.commands.score_depth",
    "bench.commands.gt_depth",
    "reports.depth_table",
)


def test_depth_modules_do_not_import_torch():
    code = (
        "import sys, numpy as np\n"
        + "".join(f"import {m}\n" for m in MODULES)
        + "from metrics.depth import EIGEN_SELFMONOSF, DepthPrediction, score_frame\n"
        + "score_frame(np.ones((4, 6)), DepthPrediction(np.ones((2, 3)), 'disparity'), EIGEN_SELFMONOSF, fx=1.0)\n"
        + "assert 'torch' not in sys.modules, 'torch was imported'\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 0, result.stderr
