"""Benchmark harness: ``python -m benchmarks [NAME ...] [--quick]`` prints one table per module.

Each ``benchmarks/bench_*.py`` defines ``run(quick: bool) -> list[dict]``; every dict is a
row (same keys within a module). Timings are medians over repeats (:func:`median_time`),
and speed claims are ratios against the paper's ``upwind`` scheme run in the same process.
"""
