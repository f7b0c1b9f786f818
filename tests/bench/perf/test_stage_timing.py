"""Exclusive per-stage time attribution through module hooks."""

from __future__ import annotations

import time

import pytest
import torch
from monosf.bench.perf.stage_timing import StageTimer, time_stages


class FakeClock:
    """A clock that only moves when a module says it spent time: exact, load-independent timings."""

    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


class Spend(torch.nn.Module):
    """Spends ``seconds`` on ``clock`` (then runs ``inner``, if any)."""

    def __init__(self, clock: FakeClock, seconds: float, inner: torch.nn.Module | None = None):
        super().__init__()
        self.clock, self.seconds, self.inner = clock, seconds, inner

    def forward(self, x):
        self.clock.now += self.seconds
        return self.inner(x) if self.inner is not None else x


def test_nested_stage_time_is_credited_to_the_inner_stage_only():
    clock = FakeClock()
    inner = Spend(clock, 0.02)
    outer = Spend(clock, 0.01, inner)
    with StageTimer({"outer": [outer], "inner": [inner]}, clock) as timer:
        outer(torch.zeros(1))
        outer(torch.zeros(1))
    assert timer.calls == {"outer": 2, "inner": 2}
    assert timer.seconds["inner"] == pytest.approx(0.04)
    # outer's own time is 2 x 0.01 s; the inner 0.04 s must not be counted again
    assert timer.seconds["outer"] == pytest.approx(0.02)


def test_hooks_are_removed_on_exit():
    module = Spend(FakeClock(), 0.0)
    with StageTimer({"s": [module]}) as timer:
        module(torch.zeros(1))
    module(torch.zeros(1))
    assert timer.calls["s"] == 1
    assert not module._forward_hooks and not module._forward_pre_hooks


def test_time_stages_reports_other_as_the_remainder():
    clock = FakeClock()
    stage = Spend(clock, 0.01)

    def forward():
        stage(torch.zeros(1))
        clock.now += 0.005  # time no hooked module covers

    result = time_stages(forward, {"stage": [stage]}, runs=2, warmup=1, clock=clock)
    assert result == pytest.approx({"stage": 0.01, "other": 0.005, "total": 0.015})


def test_the_real_clock_measures_real_work():
    stage = Spend(FakeClock(), 0.0)

    def forward():
        stage(torch.zeros(1))
        time.sleep(0.002)

    result = time_stages(forward, {"stage": [stage]}, runs=2, warmup=0)
    assert result["stage"] + result["other"] == pytest.approx(result["total"])
    assert result["other"] >= 0.002  # a lower bound only: load can make it longer, never shorter


def test_reserved_and_empty_stage_names_are_rejected():
    with pytest.raises(ValueError):
        StageTimer({"other": [Spend(FakeClock(), 0.0)]})
    with pytest.raises(ValueError):
        StageTimer({"empty": []})
