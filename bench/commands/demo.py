"""``monosf demo``: the suite on data it makes itself — no downloads, a few seconds."""

from __future__ import annotations

NAME = "demo"
HELP = "generate a small KITTI-format example (GT with holes, a perturbed prediction) and score it"


def add_arguments(parser) -> None:
    parser.add_argument("--out", default="results/demo", help="output folder (default: results/demo)")
    parser.add_argument("--frames", type=int, default=4, help="number of example frames")
    parser.add_argument("--seed", type=int, default=0)


def run(args) -> int:
    import shutil
    import tempfile
    from pathlib import Path

    from bench.cli import main as monosf
    from bench.example_data import write_example

    out = Path(args.out)
    with tempfile.TemporaryDirectory(prefix="monosf-demo-") as tmp:
        gt, pred = write_example(Path(tmp), n_frames=args.frames, height=120, width=400, seed=args.seed)
        code = monosf(
            ["score", str(gt), str(pred), "--out", str(out / "score"), "--error-maps", "--workers", "2"]
        )
        if code:
            return code
        data = out / "data"
        if data.exists():
            shutil.rmtree(data)
        shutil.copytree(tmp, data)
    print(f"demo data in {out / 'data'}; scores, devkit files, tables and error maps in {out / 'score'}")
    return 0
