"""Writers that race or die (issue 13): two processes writing one output, a writer killed by SIGKILL, two
``monosf run`` sharing one cache, staging owned by a recycled pid, and warnings that must name the final
path. Real processes and real folders; no mocks."""

from __future__ import annotations

import json
import multiprocessing
import os
import signal
import subprocess
import sys
import textwrap
import warnings
from pathlib import Path

import pytest
from monosf.bench.cli import main
from monosf.bench.data.synthetic_scene import make_scene_flow_dataset
from monosf.bench.results import atomic
from monosf.bench.results.atomic import atomic_output_dir, exchange
from monosf.bench.results.output_paths import MARKER, claim_output_dir, read_marker
from monosf.metrics.io import staging

REPO = Path(__file__).resolve().parents[3]
EXPERIMENT = """
id = "{id}"
title = "Writers test"
paper_label = "table:writers"

[[columns]]
metric = "D1-all"
header = "D1-all"

[[rows]]
id = "far"
label = "A constant disparity beyond the PNG range"
data = "kitti-2015-train"
[rows.runs.sceneflow]
adapter = "constant-disparity"
protocol = "devkit"
options = {{ value = {value} }}
"""


def leftovers(folder: Path) -> list[Path]:
    """Staging or set-aside entries anywhere under ``folder``."""
    return [p for p in folder.rglob(".*") if ".partial-" in p.name or ".old-" in p.name]


@pytest.fixture(scope="module")
def data(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("writers")
    make_scene_flow_dataset(root / "data", n_frames=2, height=32, width=64)
    assert (
        main(["predict", "--adapter", "zero-flow", "--data", str(root / "data"), "--out", str(root / "pred")])
        == 0
    )
    return root


def _monosf(*argv) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "monosf.bench.cli", *map(str, argv)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO,
    )  # fmt: skip


def test_two_processes_scoring_into_one_out_leave_one_complete_result(data, tmp_path):
    out = tmp_path / "out"
    for _ in range(3):
        writers = [
            _monosf("score", data / "data", data / "pred", "--out", out, "--frames", frame, "--quiet")
            for frame in ("0", "1")
        ]
        for writer in writers:
            _, err = writer.communicate(timeout=120)
            assert writer.returncode == 0, err
            assert "Traceback" not in err
        assert leftovers(tmp_path) == [] and sorted(p.name for p in tmp_path.iterdir()) == ["out"]
        document = json.loads((out / "metrics.json").read_text())
        assert document["frames"] in (["000000"], ["000001"])  # one writer's result, whole
        rows = (out / "per_frame.csv").read_text().splitlines()[1:]
        assert [row.split(",")[0] for row in rows] == document["frames"]
        assert read_marker(out)["files"] == sorted(
            p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file() and p.name != MARKER
        )


def _write_rounds(out: str, writer: int, rounds: int, queue) -> None:
    try:
        for n in range(rounds):
            with atomic_output_dir(claim_output_dir(out, "test writer", option="", announce=False)) as folder:
                (folder / "writer.txt").write_text(f"{writer}\n")
                (folder / "round.txt").write_text(f"{n}\n")
                (folder / "sub").mkdir()
                (folder / "sub" / "copy.txt").write_text(f"{writer} {n}\n")
        queue.put((writer, None))
    except BaseException as error:  # noqa: BLE001 - reported to the test
        queue.put((writer, repr(error)))


@pytest.mark.parametrize("swap", ["renameat2", "rename-aside"])
def test_many_concurrent_swaps_never_fail_nor_leave_staging(tmp_path, monkeypatch, swap):
    if swap == "rename-aside":  # the fallback for systems and file systems without RENAME_EXCHANGE
        monkeypatch.setattr(atomic, "exchange", lambda a, b: False)
    else:
        assert exchange(*_two_folders(tmp_path / "probe")), "renameat2 is expected on Linux"
    out = tmp_path / "out"
    context = multiprocessing.get_context("fork")
    queue = context.Queue()
    writers = [context.Process(target=_write_rounds, args=(str(out), i, 25, queue)) for i in range(2)]
    for writer in writers:
        writer.start()
    results = [queue.get(timeout=120) for _ in writers]
    for writer in writers:
        writer.join(timeout=60)
    assert [error for _, error in results] == [None, None]
    assert leftovers(tmp_path) == []
    writer = (out / "writer.txt").read_text().strip()
    n = (out / "round.txt").read_text().strip()
    assert (out / "sub" / "copy.txt").read_text() == f"{writer} {n}\n"  # one write, complete
    assert read_marker(out)["files"] == ["round.txt", "sub/copy.txt", "writer.txt"]


def _two_folders(root: Path) -> tuple[Path, Path]:
    a, b = root / "a", root / "b"
    a.mkdir(parents=True)
    b.mkdir()
    (a / "in-a").touch()
    return a, b


def test_exchange_swaps_two_folders(tmp_path):
    a, b = _two_folders(tmp_path)
    assert exchange(a, b)
    assert [p.name for p in b.iterdir()] == ["in-a"] and list(a.iterdir()) == []


KILLED_WRITER = textwrap.dedent(
    """
    import sys, time
    from monosf.bench.results.atomic import atomic_output_dir
    from monosf.metrics.io.staging import make_staging_dir
    where, what = sys.argv[1], sys.argv[2]
    if what == "folder":
        with atomic_output_dir(where) as folder:
            (folder / "half.txt").write_text("half written")
            print("ready", flush=True)
            time.sleep(120)
    else:  # a frame staged in a prediction cache entry, as the runner stages it
        folder = make_staging_dir(where, "000000_10")
        (folder / "000000_10.npz").write_bytes(b"half written")
        print("ready", flush=True)
        time.sleep(120)
    """
)


def _kill_while_writing(where: Path, what: str) -> list[Path]:
    """Start a writer, SIGKILL it mid-write; returns the staging it left."""
    child = subprocess.Popen(
        [sys.executable, "-c", KILLED_WRITER, str(where), what], stdout=subprocess.PIPE, text=True, cwd=REPO
    )
    assert child.stdout.readline().strip() == "ready"
    os.kill(child.pid, signal.SIGKILL)
    child.wait(timeout=30)
    folder = where.parent if what == "folder" else where
    left = leftovers(folder)
    assert len(left) == 1 and str(child.pid) in left[0].name
    return left


def test_the_next_writer_removes_what_a_killed_writer_staged(data, tmp_path):
    (tmp_path / "user.txt").write_text("keep")
    _kill_while_writing(tmp_path / "score", "folder")
    (tmp_path / ".score.partial-abc123").mkdir()  # a name that is not ours (no owner in it): kept
    score = ["score", str(data / "data"), str(data / "pred"), "--quiet"]
    assert main([*score, "--out", str(tmp_path / "other")]) == 0  # another output in the same parent
    assert leftovers(tmp_path) == [tmp_path / ".score.partial-abc123"]
    assert (tmp_path / "user.txt").read_text() == "keep"
    assert sorted(p.name for p in tmp_path.iterdir()) == [".score.partial-abc123", "other", "user.txt"]


def test_a_run_cleans_the_frame_staging_of_a_killed_run(data, tmp_path):
    experiment = tmp_path / "writers.toml"
    experiment.write_text(EXPERIMENT.format(id="writers", value=20))
    run = [
        "run",
        str(experiment),
        "--data",
        f"kitti-2015-train={data / 'data'}",
        "--results",
        str(tmp_path / "r"),
    ]
    assert main(run) == 0
    (entry,) = (tmp_path / "r" / ".cache" / "predictions").iterdir()
    _kill_while_writing(entry, "frame")
    assert main(run) == 0  # served from the cache, and the killed run's staging is gone
    assert leftovers(tmp_path / "r") == []


def test_staging_of_a_recycled_pid_or_another_host_is_judged_correctly(tmp_path):
    pid, start = os.getpid(), staging.process_start(os.getpid())
    assert start > 0
    host = staging.host_tag()
    mine = f".out.partial-{host}-{pid}-{start}-0123abcd"
    recycled = f".out.partial-{host}-{pid}-{start + 1}-0123abcd"  # same pid, another process's start time
    foreign_host = f".out.partial-{'0' * 8 if host != '0' * 8 else '1' * 8}-{pid}-{start + 1}-0123abcd"
    gone = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True
    )
    dead = f".out.old-{host}-{int(gone.stdout)}-1-0123abcd"
    for name in (mine, recycled, foreign_host, dead, "notes.partial-1-2"):
        (tmp_path / name).mkdir()
    removed = staging.remove_stale(tmp_path)
    assert sorted(p.name for p in removed) == sorted([recycled, dead])
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([mine, foreign_host, "notes.partial-1-2"])


def test_two_runs_sharing_one_results_folder_do_not_collide(data, tmp_path):
    experiment = tmp_path / "writers.toml"
    experiment.write_text(EXPERIMENT.format(id="writers", value=20))
    results = tmp_path / "results"
    run = ["run", experiment, "--data", f"kitti-2015-train={data / 'data'}", "--results", results]
    for _ in range(2):
        runners = [_monosf(*run), _monosf(*run)]  # started together: within milliseconds
        for runner in runners:
            _, err = runner.communicate(timeout=180)
            assert runner.returncode == 0, err
            assert "Traceback" not in err
        assert leftovers(results) == []
    (entry,) = (results / ".cache" / "predictions").iterdir()
    assert sorted(json.loads((entry / "timing.json").read_text())) == ["000000", "000001"]
    assert sorted(json.loads((entry / "inputs.json").read_text())) == ["000000", "000001"]
    assert json.loads((results / "writers" / "far" / "sceneflow" / "metrics.json").read_text())["frames"]


def _warning_texts(record) -> list[str]:
    return [str(w.message) for w in record if issubclass(w.category, UserWarning)]


def test_clipping_warnings_name_the_final_path_not_the_staging_folder(data, tmp_path):
    out = tmp_path / "far"
    predict = [
        "predict",
        "--adapter",
        "constant-disparity",
        "--set",
        "value=300",
        "--data",
        str(data / "data"),
    ]
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        assert main([*predict, "--out", str(out)]) == 0
    texts = _warning_texts(record)
    assert texts and all(text.startswith(f"{out}/disp_") and "partial" not in text for text in texts), texts
    experiment = tmp_path / "writers.toml"
    experiment.write_text(EXPERIMENT.format(id="writers", value=300))
    run = [
        "run",
        str(experiment),
        "--data",
        f"kitti-2015-train={data / 'data'}",
        "--results",
        str(tmp_path / "r"),
    ]
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        assert main(run) == 0
    texts = _warning_texts(record)
    (entry,) = (tmp_path / "r" / ".cache" / "predictions").iterdir()
    assert texts and all(text.startswith(f"{entry}/disp_") and "partial" not in text for text in texts), texts


def test_a_run_never_touches_the_frame_staging_of_a_live_run(data, tmp_path):
    """Runner A is mid-frame (its staging folder exists) when runner B predicts the same frame: B stages
    under its own name and leaves A's alone, so A's rename still finds its file (the FileNotFoundError of
    two runs started together, made deterministic)."""
    experiment = tmp_path / "writers.toml"
    experiment.write_text(EXPERIMENT.format(id="writers", value=20))
    run = [
        "run",
        str(experiment),
        "--data",
        f"kitti-2015-train={data / 'data'}",
        "--results",
        str(tmp_path / "r"),
    ]
    assert main([*run, "--frames", "1"]) == 0
    (entry,) = (tmp_path / "r" / ".cache" / "predictions").iterdir()
    runner_a = staging.make_staging_dir(entry, "000000_10")  # this process is alive: its staging is live
    (runner_a / "000000_10.npz").write_bytes(b"runner A's frame")
    assert main(run) == 0  # runner B predicts frame 0 too
    assert (runner_a / "000000_10.npz").read_bytes() == b"runner A's frame"
    os.replace(runner_a / "000000_10.npz", entry / "000000_10.npz")
    runner_a.rmdir()
    assert leftovers(tmp_path / "r") == []


def test_a_demo_folder_being_built_is_not_taken_over_until_its_writer_is_gone(tmp_path):
    from monosf.bench.data.demo import claim_demo_dir, fresh_output_dir
    from monosf.metrics.errors import InputError

    out = tmp_path / "demo"
    with fresh_output_dir(out):
        (out / "data").mkdir()
        with pytest.raises(InputError, match=r"is being written by a running `monosf demo` \(process \d+\)"):
            claim_demo_dir(out)
    assert claim_demo_dir(out).existing() == "own"
    # a demo killed mid-run: its unfinished folder names a dead writer, so the next demo replaces it
    marker = json.loads((out / MARKER).read_text())
    gone = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True
    )
    marker.update(complete=False, writer=f"{staging.host_tag()}-{int(gone.stdout)}-1")
    (out / MARKER).write_text(json.dumps(marker))
    assert claim_demo_dir(out).existing() == "own"
