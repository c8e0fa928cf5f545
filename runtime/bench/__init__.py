"""Benchmarks of run time against error (``grainmech bench``): one module per benchmark and a shared harness."""
