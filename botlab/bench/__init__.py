"""Benchmarks and experiments that span several parts (`botlab bench NAME`), kept out of the algorithm packages."""
