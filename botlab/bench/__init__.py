"""Benchmarks and experiments that span several parts of botlab (`botlab bench NAME`): each module has
the add_arguments/run pair and prints its numbers; they live here, never inside algorithm packages."""
