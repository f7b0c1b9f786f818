"""Benchmarks: plain scripts (``python -m bench.benchmarks.<name>``) and pytest-benchmark files.

Not collected by the default test run (``testpaths = tests``); run the pytest-benchmark ones with
``pytest bench/benchmarks --benchmark-enable``.
"""
