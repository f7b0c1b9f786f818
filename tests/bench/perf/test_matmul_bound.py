"""The matrix-product bound of monosf.bench.perf.matmul_bound: arithmetic and input checks (no timing assertions)."""

from __future__ import annotations

import itertools

import pytest
from monosf.bench.perf.matmul_bound import matmul_bound, matmul_flops, measure_matmul_bound, square_product


def test_flops_of_a_square_product_by_hand():
    assert matmul_flops(1) == 2
    assert matmul_flops(2048) == 2 * 2048**3 == 17_179_869_184


def test_bound_scales_the_elapsed_time_by_flops():
    ticks = itertools.count()  # a clock that advances 1 s per reading: every product "takes" 1 s
    size = 8
    # twice the product's FLOPs take twice its time
    bound = matmul_bound(2 * matmul_flops(size) / 1e9, size=size, timer=lambda: float(next(ticks)))
    assert bound() == pytest.approx(2.0)
    assert bound() == pytest.approx(2.0)


def test_square_product_computes_the_product():
    import torch

    product = square_product(4)
    out = product()
    generator = torch.Generator().manual_seed(0)
    a, b = torch.randn(4, 4, generator=generator), torch.randn(4, 4, generator=generator)
    torch.testing.assert_close(out, a @ b)


def test_measured_bound_is_a_positive_time():
    assert measure_matmul_bound(1.0, size=16, runs=1, warmup=0) > 0


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"size": 0}, "need size >= 1"),
        ({"total_gflop": 0.0}, "total_gflop > 0"),
    ],
)
@pytest.mark.parametrize("function", [matmul_bound, measure_matmul_bound])
def test_bad_arguments_are_named(function, kwargs, message):
    arguments = {"total_gflop": 1.0, **kwargs}
    with pytest.raises(ValueError, match=message):
        function(**arguments)
