"""Scaling benchmarks (`visreuse bench`, bench/scaling.py): generated scenes, measurements,
and their outputs. Benchmarks only: nothing here asserts a time."""
