"""Benchmark scripts (``python -m bench.benchmarks.<name>``); timings live here, never in test assertions."""
