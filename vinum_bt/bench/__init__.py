"""Benchmarks that run whole missions: :mod:`vinum_bt.bench.accuracy` compares the paper's method with ours."""
