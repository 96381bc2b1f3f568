"""`botlab demo`: explore the simulated maze with the full stack in one process, and measure it."""

from botlab.demo.run import DemoParams, DemoResult, run_demo

__all__ = ["DemoParams", "DemoResult", "run_demo"]
