"""``monosf plots``: figures of score results (outlier distributions, error maps, flow colour, runtime)."""

from __future__ import annotations

NAME = "plots"
HELP = "draw per-frame outlier, error-map, flow-colour and runtime figures of score results as PNGs"


def add_arguments(parser) -> None:
    parser.add_argument(
        "results",
        nargs="*",
        metavar="RESULT_DIR",
        help="`monosf score` / `monosf run` result folders (metrics.json; error_maps/ if scored with --error-maps)",
    )
    parser.add_argument(
        "--out", required=True, metavar="DIR", help="folder for the PNGs (written atomically)"
    )
    parser.add_argument(
        "--label",
        action="append",
        default=[],
        metavar="NAME",
        help="legend name of each RESULT_DIR, in order (default: the folder name)",
    )
    parser.add_argument(
        "--frames", help="frames of the error-map and flow figures, e.g. 0,5 (default: each result's first)"
    )
    parser.add_argument(
        "--bench",
        action="append",
        default=[],
        metavar="BENCH.json",
        help="a `monosf bench --json` file whose figures join the runtime chart (repeatable)",
    )
    parser.add_argument(
        "--runtime-reference", metavar="LABEL", help="label whose runtime the others are stated as ratios of"
    )


def run(args) -> int:
    from monosf.bench.results.atomic import atomic_output_dir
    from monosf.bench.results.output_paths import claim_output_dir
    from monosf.metrics.errors import InputError
    from monosf.reports.figures.plot_set import write_plots
    from monosf.reports.figures.plots import load_score_result, runtime_entries_from_bench

    if not args.results and not args.bench:
        raise InputError("nothing to plot: give RESULT_DIR(s) and/or --bench files")
    if args.label and len(args.label) != len(args.results):
        raise InputError(f"--label given {len(args.label)} time(s) for {len(args.results)} result folder(s)")
    inputs = [("RESULT_DIR", path) for path in args.results] + [("--bench", path) for path in args.bench]
    claim = claim_output_dir(args.out, "monosf plots", inputs)
    labels = args.label or [None] * len(args.results)
    results = [load_score_result(path, label) for path, label in zip(args.results, labels, strict=True)]
    runtimes = [entry for path in args.bench for entry in runtime_entries_from_bench(path)]
    with atomic_output_dir(claim) as staging:
        done = write_plots(results, staging, args.frames, runtimes, args.runtime_reference)
    for note in done.notes:
        print(f"note: {note}")
    print(f"wrote {len(done.files)} figure(s) to {args.out}")
    return 0
