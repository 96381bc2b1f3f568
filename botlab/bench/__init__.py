"""Benchmarks and experiments (`botlab bench NAME`): they import the algorithm packages, never the reverse."""
