"""Exclusive per-stage time attribution through module hooks."""

from __future__ import annotations

import time

import pytest
import torch

from bench.stage_timing import StageTimer, time_stages


class Sleep(torch.nn.Module):
    def __init__(self, seconds: float, inner: torch.nn.Module | None = None):
        super().__init__()
        self.seconds = seconds
        self.inner = inner

    def forward(self, x):
        time.sleep(self.seconds)
        return self.inner(x) if self.inner is not None else x


def test_nested_stage_time_is_credited_to_the_inner_stage_only():
    inner = Sleep(0.02)
    outer = Sleep(0.01, inner)
    with StageTimer({"outer": [outer], "inner": [inner]}) as timer:
        outer(torch.zeros(1))
        outer(torch.zeros(1))
    assert timer.calls == {"outer": 2, "inner": 2}
    assert timer.seconds["inner"] >= 0.04
    # outer's own sleeps are 2 x 0.01 s; the inner 0.04 s must not be counted again
    assert 0.02 <= timer.seconds["outer"] < 0.04


def test_hooks_are_removed_on_exit():
    module = Sleep(0.0)
    with StageTimer({"s": [module]}) as timer:
        module(torch.zeros(1))
    module(torch.zeros(1))
    assert timer.calls["s"] == 1
    assert not module._forward_hooks and not module._forward_pre_hooks


def test_time_stages_reports_other_as_the_remainder():
    stage = Sleep(0.01)

    def forward():
        stage(torch.zeros(1))
        time.sleep(0.005)

    result = time_stages(forward, {"stage": [stage]}, runs=2, warmup=0)
    assert set(result) == {"stage", "other", "total"}
    assert result["stage"] + result["other"] == pytest.approx(result["total"])
    assert result["other"] >= 0.005


def test_reserved_and_empty_stage_names_are_rejected():
    with pytest.raises(ValueError):
        StageTimer({"other": [Sleep(0.0)]})
    with pytest.raises(ValueError):
        StageTimer({"empty": []})
