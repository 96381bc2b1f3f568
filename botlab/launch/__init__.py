"""`botlab launch`: the stack as supervised OS processes (robot or simulator)."""

from botlab.launch.supervisor import ProcessSpec, Supervisor, SupervisorParams

__all__ = ["ProcessSpec", "Supervisor", "SupervisorParams"]
