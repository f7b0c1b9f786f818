"""The adapter registry: built-ins, did-you-mean, and real entry-point plugins installed with pip."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
from monosf.adapters import registry
from monosf.bench.cli import main
from monosf.bench.results.output_paths import MARKER
from monosf.metrics.errors import InputError

from tests.example_data import write_example

PLUGIN = Path(__file__).resolve().parents[1] / "plugin_example"


def _pip_install(source: Path, target: Path) -> None:
    command = [
        sys.executable,
        "-m",
        "pip",
        "install",
        "--quiet",
        "--no-deps",
        "--no-index",
        "--no-build-isolation",
    ]
    subprocess.run([*command, "--target", str(target), str(source)], check=True, capture_output=True)


@pytest.fixture
def plugin_site(tmp_path, monkeypatch):
    """The example plugin package installed by pip into a private site folder on sys.path."""
    site = tmp_path / "site"
    source = tmp_path / "plugin_src"  # a copy: building in place would leave build/ in the repository
    shutil.copytree(PLUGIN, source)
    _pip_install(source, site)
    monkeypatch.syspath_prepend(str(site))
    registry.refresh()
    yield site
    registry.refresh()


def test_unknown_name_suggests_the_closest():
    with pytest.raises(InputError, match="did you mean 'folder'"):
        registry.get_spec("foldr")
    with pytest.raises(InputError, match="monosf adapters"):
        registry.get_spec("zzzzzz")


def test_unknown_option_and_missing_checkpoint_are_input_errors():
    with pytest.raises(InputError, match="no option 'colour'"):
        registry.create("folder", colour="red")
    needing = [s for s in registry.available().values() if s.needs_checkpoint]
    for spec in needing[:1]:
        with pytest.raises(InputError, match="needs --checkpoint"):
            registry.create(spec.name)


def test_installed_plugin_is_discovered_listed_and_runs_end_to_end(plugin_site, tmp_path, capsys):
    spec = registry.get_spec("example-constant-flow")
    assert spec.source == "monosf_example_plugin:specs" and spec.task == "flow"
    assert main(["adapters", "--json"]) == 0
    listed = json.loads(capsys.readouterr().out)
    assert "example-constant-flow" in [a["name"] for a in listed["adapters"]]
    assert listed["broken_plugins"] == []

    gt, _ = write_example(tmp_path / "data", n_frames=2, height=30, width=80)
    rng = np.random.default_rng(0)
    for i in range(2):
        for suffix in ("10", "11"):
            path = tmp_path / "data" / "image_2" / f"{i:06d}_{suffix}.png"
            path.parent.mkdir(parents=True, exist_ok=True)
            cv2.imwrite(str(path), rng.integers(0, 255, (30, 80, 3), dtype=np.uint8))
    out = tmp_path / "pred"
    args = [
        "predict",
        "--adapter",
        "example-constant-flow",
        "--data",
        str(tmp_path / "data"),
        "--out",
        str(out),
    ]
    assert main([*args, "--set", "u=2.5", "--set", "v=-1"]) == 0
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "flow", "prediction_info.json"]
    assert main(["score", str(gt), str(out), "--out", str(tmp_path / "score"), "--quiet"]) == 0
    metrics = json.loads((tmp_path / "score" / "metrics.json").read_text())["metrics"]
    assert set(k.split("-")[0] for k in metrics) == {"Fl"}
    assert 0.0 < metrics["Fl-all"] <= 100.0


def test_a_broken_plugin_is_reported_and_does_not_break_the_others(plugin_site, tmp_path, capsys):
    broken = tmp_path / "broken_src"
    (broken / "monosf_broken_plugin").mkdir(parents=True)
    (broken / "monosf_broken_plugin" / "__init__.py").write_text(
        "raise ImportError('needs a library that is absent')\n"
    )
    (broken / "pyproject.toml").write_text(
        '[build-system]\nrequires = ["setuptools>=61"]\nbuild-backend = "setuptools.build_meta"\n'
        '[project]\nname = "monosf-broken-plugin"\nversion = "0.1"\n'
        '[project.entry-points."monosf.adapters"]\nbroken = "monosf_broken_plugin:specs"\n'
    )
    _pip_install(broken, plugin_site)
    registry.refresh()
    assert "example-constant-flow" in registry.available()
    problems = registry.problems()
    assert len(problems) == 1 and "needs a library that is absent" in problems[0]
    assert main(["adapters"]) == 0
    captured = capsys.readouterr()
    assert "example-constant-flow" in captured.out
    assert "broken plugin: broken" in captured.err
