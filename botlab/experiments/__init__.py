"""Experiments and harnesses that drive the whole stack: simulator checks, scripted runs, routes, A* cases.

They sit above the algorithm packages (and the bridge) and import them; no algorithm
package imports this one. Modules are imported by name (numba kernels load late).
"""
