"""snake_taichi benchmarks (``python -m bench``)."""
