"""Benchmarks of the generated model (``python -m benchmarks.run``)."""
