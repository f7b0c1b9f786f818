"""The bundled sample of this repository's own accuracy gate (``tests/bench/gate/test_ci_gate.py``).

The sample is made, not stored: the synthetic KITTI-format scene of :mod:`monosf.bench.data.synthetic_scene`
(``SAMPLE``; frame i depends only on (seed, i), so it is the same on every run), predicted by the
weight-free baselines of ``ADAPTERS`` and scored with the devkit protocol. The committed baselines
``tests/baselines/<adapter>.json`` hold only what ``monosf check`` compares: the flat metrics, the
protocol card and the frame list.

Regenerate them (only when a change is meant to move the numbers, in the same commit)::

    .venv/bin/python -m tests.ci_sample
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

from monosf.bench.cli import main
from monosf.bench.data.synthetic_scene import make_scene_flow_dataset

SAMPLE = {"n_frames": 3, "height": 64, "width": 208, "seed": 0}
ADAPTERS = ("opencv-stereo", "zero-flow")
BASELINE_DIR = Path(__file__).resolve().parent / "baselines"
REGENERATE = ".venv/bin/python -m tests.ci_sample"


def make_sample(root: Path) -> Path:
    """Write the sample dataset to ``root/data``; returns that folder."""
    data = root / "data"
    make_scene_flow_dataset(data, **SAMPLE)
    return data


def predict_and_score(data: Path, adapter: str, root: Path) -> Path:
    """``monosf predict`` then ``monosf score`` (devkit protocol); returns the score folder."""
    pred, score = root / f"pred-{adapter}", root / f"score-{adapter}"
    if main(["predict", "--adapter", adapter, "--data", str(data), "--out", str(pred)]):
        raise RuntimeError(f"monosf predict --adapter {adapter} failed")
    if main(["score", str(data), str(pred), "--out", str(score), "--quiet"]):
        raise RuntimeError(f"monosf score of {adapter} failed")
    return score


def baseline_document(score_dir: Path, adapter: str) -> dict:
    """The part of a score's metrics.json that a baseline keeps, and how it was made."""
    document = json.loads((score_dir / "metrics.json").read_text())
    return {
        "schema": document["schema"],
        "kind": document["kind"],
        "protocol": document["protocol"],
        "metrics": document["metrics"],
        "frames": document["frames"],
        "sample": {
            "generator": "monosf.bench.data.synthetic_scene.make_scene_flow_dataset",
            **SAMPLE,
            "adapter": adapter,
        },
        "regenerate": REGENERATE,
    }


def write_baselines(out_dir: Path = BASELINE_DIR) -> list[Path]:
    """Make the sample, score every adapter of ``ADAPTERS`` and write ``out_dir/<adapter>.json``."""
    written = []
    with tempfile.TemporaryDirectory(prefix="monosf-ci-sample-") as tmp:
        data = make_sample(Path(tmp))
        for adapter in ADAPTERS:
            document = baseline_document(predict_and_score(data, adapter, Path(tmp)), adapter)
            path = out_dir / f"{adapter}.json"
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(json.dumps(document, indent=1) + "\n")
            written.append(path)
    return written


if __name__ == "__main__":
    for written_path in write_baselines():
        print(f"wrote {written_path}")
    sys.exit(0)
