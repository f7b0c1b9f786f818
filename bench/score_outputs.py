"""The output folder of ``monosf score`` / ``monosf merge``, and reading a result back.

```
OUT/devkit/stats_<benchmark>.txt            the devkit's files, byte-identical
OUT/devkit/errors_<benchmark>/<id>_10.txt   ... for every frame (the devkit writes the first 20)
OUT/metrics.json                            figures (percent), counts, per-frame counts, protocol, provenance
OUT/per_frame.csv                           one row per frame: every count and rate
OUT/table.md, OUT/table.tex                 the KITTI-style summary
OUT/inputs.sha256                           sha256 of every input file (``sha256sum -c`` format)
OUT/error_maps/                             with --error-maps: error and colour images
OUT/.monosf-output.json                     the marker of bench.output_paths: who wrote the folder, its files
```
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from bench.output_paths import legacy_layout
from bench.provenance import digest_of_hashes, environment
from metrics import devkit_files, kitti
from metrics.errors import InputError
from metrics.kitti_folder import PROTOCOL_CARDS, FolderScore
from reports import kitti_table

SCHEMA = "monosf-bench/kitti-scene-flow/1"
# A result folder written before output markers existed (bench.output_paths): replaced like a marked one.
LEGACY_LAYOUT = legacy_layout(
    "metrics.json",
    SCHEMA,
    ("devkit", "metrics.json", "per_frame.csv", "table.md", "table.tex", "inputs.sha256", "error_maps"),
)


def result_document(score: FolderScore, sources: dict[str, str]) -> dict:
    """The metrics.json content (deterministic for the same inputs: no clock, no host-specific order)."""
    fields = list(kitti.COUNT_FIELDS) if score.protocol == "devkit" else ["outliers", "gt_pixels"]
    return {
        "schema": SCHEMA,
        "kind": "kitti-scene-flow",
        "protocol": PROTOCOL_CARDS[score.protocol],
        "metrics": score.metrics(),
        "has_obj_map": score.has_obj_map,
        "frames": list(score.frame_ids),
        "count_fields": fields,
        "counts": {name: [int(v) for v in c.sum(axis=0)] for name, c in score.counts.items()},
        "frame_counts": {name: c.astype(int).tolist() for name, c in score.counts.items()},
        "provenance": {
            "sources": sources,
            "inputs_sha256": digest_of_hashes(score.input_hashes),
            "input_files": len(score.input_hashes),
            "environment": environment(),
        },
    }


def write_score(staging: Path, score: FolderScore, sources: dict[str, str]) -> dict:
    """Write every output file of a scoring run into ``staging``; returns the metrics.json document."""
    document = result_document(score, sources)
    if score.protocol == "devkit":
        devkit_dir = staging / "devkit"
        devkit_dir.mkdir(parents=True, exist_ok=True)
        for name, counts in score.counts.items():
            (devkit_dir / f"stats_{name}.txt").write_text(devkit_files.stats_file_text(counts))
            errors_dir = devkit_dir / f"errors_{name}"
            errors_dir.mkdir(exist_ok=True)
            for frame_id, frame_counts in zip(score.frame_ids, counts, strict=True):
                (errors_dir / f"{frame_id}_10.txt").write_text(devkit_files.error_file_text(frame_counts))
    (staging / "metrics.json").write_text(json.dumps(document, indent=1) + "\n")
    rows = score.per_frame_rows()
    with open(staging / "per_frame.csv", "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    caption = f"KITTI 2015 scene flow, protocol {score.protocol}, {len(score.frame_ids)} frames"
    (staging / "table.md").write_text(kitti_table.to_markdown(document["metrics"], score.protocol, caption))
    (staging / "table.tex").write_text(kitti_table.to_latex(document["metrics"], score.protocol, caption))
    (staging / "inputs.sha256").write_text(
        "".join(f"{h}  {n}\n" for n, h in sorted(score.input_hashes.items()))
    )
    return document


def load_result(out_dir: str | Path) -> tuple[FolderScore, dict]:
    """Read a scoring result (folder or its metrics.json) back: the :class:`FolderScore` and the document."""
    out_dir = Path(out_dir)
    path = out_dir / "metrics.json" if out_dir.is_dir() else out_dir
    try:
        document = json.loads(path.read_text())
    except (OSError, ValueError) as error:
        raise InputError(f"{path}: cannot read result ({error.__class__.__name__})") from None
    if not isinstance(document, dict) or document.get("schema") != SCHEMA:
        raise InputError(f"{path}: not a monosf score result")
    try:
        counts = {name: np.array(rows, dtype=np.int64) for name, rows in document["frame_counts"].items()}
        hashes = {}
        sums = path.parent / "inputs.sha256"
        if sums.is_file():
            for line in sums.read_text().splitlines():
                digest, name = line.split("  ", 1)
                hashes[name] = digest
        score = FolderScore(
            document["protocol"]["name"],
            list(document["frames"]),
            counts,
            bool(document["has_obj_map"]),
            hashes,
        )
    except (KeyError, TypeError, ValueError) as error:
        raise InputError(f"{path}: malformed result ({error})") from None
    return score, document
