"""Benchmarks (`botlab bench NAME` -> botlab.bench.NAME): they import the algorithm packages, never the reverse.

Each module has the add_arguments/run pair that botlab.cli.bench drives; nothing is
imported here, so that listing the benches does not compile numba kernels.
"""
