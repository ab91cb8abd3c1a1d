"""Benchmarks: ``python -m benchmarks`` prints every figure with its target and the machine."""
