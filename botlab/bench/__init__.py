"""Benchmarks run by `botlab bench NAME` (each module has add_arguments/run), apart from the algorithm packages."""
