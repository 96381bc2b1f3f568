"""The lift's step response and homing through the bridge and the simulator's board (tests, the README figure).

Kept apart from the controller: it drives a BridgeSim, publishes MBOT_LIFT_CMD and
measures the simulator's true carriage height.
"""

from __future__ import annotations

from dataclasses import dataclass

from botlab.channels import F24
from firmware_bridge.lift_messages import lift_command


@dataclass(frozen=True)
class StepResponse:
    load_kg: float
    target: float
    settle_s: float        # first time after which the height stays within `band` of the target (inf: never)
    peak: float            # highest true height during the step
    final: float
    band: float

    @property
    def overshoot(self) -> float:
        return max(0.0, self.peak - self.target)


def home(sim, start_height: float, seconds: float = 3.0) -> tuple[float, float]:
    """Put the carriage at `start_height`, let the bridge home it; returns (true height, estimated height)."""
    sim.sim.board.lift.height = start_height
    sim.bridge.lift.home()
    sim.run(seconds)
    return sim.sim.board.lift.height, sim.bridge.lift.status.height


def step(sim, target: float, load_kg: float = 0.0, seconds: float = 2.5, band: float = 0.002) -> StepResponse:
    """Command `target` from rest and record the true height every 10 ms of simulated time."""
    sim.sim.board.lift_load_kg = load_kg
    sim.run(0.5)
    start = sim.t
    trace: list[tuple[float, float]] = []
    sim.publish(F24.lift_command, lift_command(sim.t, target))
    sim.run(seconds, on_step=lambda s: trace.append(((s.t - start) * 1e-6, s.sim.board.lift.height)))
    settle = float("inf")
    for i, (t, _) in enumerate(trace):
        if all(abs(h - target) <= band for _, h in trace[i:]):
            settle = t
            break
    return StepResponse(load_kg, target, settle, max(h for _, h in trace), trace[-1][1], band)
