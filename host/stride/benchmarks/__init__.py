"""Benchmarks run by `make bench`: each module here defines `run() -> None`, which prints
its figures (measured side by side in one run; nothing is asserted)."""
