"""``monosf merge``: add up the counts of results scored on disjoint frame shards."""

from __future__ import annotations

NAME = "merge"
HELP = (
    "merge `monosf score` or `monosf score-depth` results of consecutive frame shards into one exact result"
)


def add_arguments(parser) -> None:
    parser.add_argument("results", nargs="+", metavar="RESULT_DIR", help="output folders of `monosf score`")
    parser.add_argument("--out", required=True, metavar="OUT_DIR")
    parser.add_argument("--quiet", action="store_true", help="do not print the summary table")


def _claim(args):
    """The --out folder: apart from every RESULT_DIR; replaces an earlier merge, or a `monosf run` result (what
    `monosf run --merge-shards` merges into), or such a folder from before output markers existed."""
    from bench import depth_merge, score_outputs
    from bench.output_paths import claim_output_dir

    def legacy(folder) -> bool:
        return score_outputs.LEGACY_LAYOUT(folder) or depth_merge.LEGACY_LAYOUT(folder)

    inputs = [("RESULT_DIR", path) for path in args.results]
    return claim_output_dir(args.out, "monosf merge", inputs, replaces=("monosf run",), legacy=legacy)


def run(args) -> int:
    from bench.atomic import atomic_output_dir
    from bench.score_outputs import load_result, write_score
    from metrics.errors import InputError
    from metrics.kitti_folder import FolderScore
    from reports import kitti_table

    claim = _claim(args)
    if _is_depth_result(args.results[0]):
        return _merge_depth(args, claim)
    loaded = [load_result(path) for path in args.results]
    sources = [document.get("provenance", {}).get("sources", {}) for _, document in loaded]
    for path, source in zip(args.results[1:], sources[1:], strict=True):
        if source != sources[0]:
            raise InputError(f"{path}: scored against other GT/prediction folders than {args.results[0]}")
    merged = FolderScore.merge(score for score, _ in loaded)
    with atomic_output_dir(claim) as staging:
        document = write_score(staging, merged, sources[0])
    if not args.quiet:
        print(kitti_table.to_text(document["metrics"], merged.protocol), end="")
    return 0


def _is_depth_result(path) -> bool:
    import json
    from pathlib import Path

    document_path = Path(path) / "metrics.json"
    try:
        return json.loads(document_path.read_text()).get("schema") == "monosf-bench/depth/1"
    except (OSError, ValueError, AttributeError):
        return False  # load_result reports the problem


def _merge_depth(args, claim) -> int:
    import json
    from pathlib import Path

    from bench.atomic import atomic_output_dir
    from bench.depth_merge import merge_depth_results, per_frame_text
    from reports.depth_table import render_latex, render_markdown

    document, rows = merge_depth_results([Path(p) for p in args.results])
    label = Path(args.out).name
    with atomic_output_dir(claim) as staging:
        (staging / "metrics.json").write_text(json.dumps(document, indent=2) + "\n")
        (staging / "per_frame.csv").write_text(per_frame_text(rows))
        (staging / "table.md").write_text(render_markdown(document, label))
        (staging / "table.tex").write_text(render_latex(document, label))
    if not args.quiet:
        print(render_markdown(document, label), end="")
    return 0
