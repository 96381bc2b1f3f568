"""Benchmarks and experiments (`botlab bench NAME`): kept apart from the algorithm packages, which never import them."""
