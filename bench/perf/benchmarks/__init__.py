"""Benchmark scripts (``python -m monosf.bench.perf.benchmarks.<name>``); timings live here, never in test assertions.

The pytest-benchmark files (``test_*.py``) are not collected by the default test run (``testpaths =
tests``); run them with ``pytest bench/perf/benchmarks --benchmark-enable``.
"""
