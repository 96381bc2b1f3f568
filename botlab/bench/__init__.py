"""Benchmarks of the parts the open issues add (`botlab bench NAME`); each module has add_arguments/run."""
