"""``monosf merge``: add up the counts of results scored on disjoint frame shards."""

from __future__ import annotations

NAME = "merge"
HELP = "merge `monosf score` results of disjoint frame sets (e.g. --frames shards) into one exact result"


def add_arguments(parser) -> None:
    parser.add_argument("results", nargs="+", metavar="RESULT_DIR", help="output folders of `monosf score`")
    parser.add_argument("--out", required=True, metavar="OUT_DIR")
    parser.add_argument("--quiet", action="store_true", help="do not print the summary table")


def run(args) -> int:
    from bench.atomic import atomic_output_dir
    from bench.score_outputs import load_result, write_score
    from metrics.errors import InputError
    from metrics.kitti_folder import FolderScore
    from reports import kitti_table

    loaded = [load_result(path) for path in args.results]
    sources = [document.get("provenance", {}).get("sources", {}) for _, document in loaded]
    for path, source in zip(args.results[1:], sources[1:], strict=True):
        if source != sources[0]:
            raise InputError(f"{path}: scored against other GT/prediction folders than {args.results[0]}")
    merged = FolderScore.merge(score for score, _ in loaded)
    with atomic_output_dir(args.out) as staging:
        document = write_score(staging, merged, sources[0])
    if not args.quiet:
        print(kitti_table.to_text(document["metrics"], merged.protocol), end="")
    return 0
