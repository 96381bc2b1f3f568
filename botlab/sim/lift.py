"""Physics of the simulated fork lift: a DC gearmotor driving a carriage on a belt, with end stops.

The carriage has mass, dry and viscous friction and the weight of whatever the forks
carry (`load_kg`, set by the cubes); the motor has an electrical lag, back-EMF and a
static-friction dead band, like the wheel motors. At either end stop the carriage
stops dead: driving into the bottom stop stalls the motor, which is what homing
detects from the encoder. Damping is integrated implicitly, so the stiff belt drive
is stable at the simulator's 2 ms step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from botlab.lift_geometry import LIFT, LiftGeometry

GRAVITY = 9.81


@dataclass(frozen=True)
class LiftPhysicsParams:
    """The lift's drive train as torques at the pulley and forces on the carriage (N m, N, kg, s)."""

    carriage_mass: float = 0.08        # kg: carriage + forks
    torque_per_duty: float = 0.12      # N m at the pulley at duty 1, stalled
    back_emf: float = 0.0030           # N m per rad/s at the pulley
    motor_coulomb: float = 0.0025      # N m: dry friction of the gearmotor
    static_ratio: float = 1.3          # breakaway / running dry friction
    rotor_inertia: float = 1.0e-5      # kg m^2 reflected to the pulley
    carriage_friction: float = 0.25    # N: the carriage's dry friction on its rails
    carriage_viscous: float = 1.0      # N per m/s
    electrical_tau: float = 0.004      # s
    start_height: float = 0.0          # m: where the carriage is when the simulation starts


class LiftPhysics:
    """The carriage's true state; `step(dt, duty, load_kg)` advances it, `ticks()` is its encoder."""

    def __init__(self, params: LiftPhysicsParams | None = None, geometry: LiftGeometry = LIFT):
        self.params = params or LiftPhysicsParams()
        self.geometry = geometry
        p = self.params
        if not (p.carriage_mass > 0 and p.torque_per_duty > 0 and p.rotor_inertia >= 0):
            from botlab.errors import BotlabError

            raise BotlabError("lift carriage_mass and torque_per_duty must be positive")
        self.height = min(geometry.top_stop, max(0.0, p.start_height))
        self.velocity = 0.0
        self.drive = 0.0                 # duty after the electrical lag
        self.duty = 0.0
        self.load_kg = 0.0
        self.at_stop = self.height <= 0.0

    def set_duty(self, duty: float) -> None:
        self.duty = min(1.0, max(-1.0, float(duty))) if math.isfinite(duty) else 0.0

    def step(self, dt: float) -> None:
        p, r = self.params, self.geometry.pulley_radius
        self.drive += (self.duty - self.drive) * (1.0 - math.exp(-dt / p.electrical_tau))
        mass = p.carriage_mass + self.load_kg + p.rotor_inertia / (r * r)
        weight = (p.carriage_mass + self.load_kg) * GRAVITY
        drive_force = self.drive * p.torque_per_duty / r
        dry = p.motor_coulomb / r + p.carriage_friction
        damping = p.back_emf / (r * r) + p.carriage_viscous   # N per m/s
        v = self.velocity
        if v == 0.0:
            push = drive_force - weight
            if abs(push) <= dry * p.static_ratio:
                self._hold_or_stop()
                return
            v_new = (push - math.copysign(dry, push)) * dt / mass
        else:
            v_new = (mass * v + dt * (drive_force - weight - math.copysign(dry, v))) / (mass + dt * damping)
            if v_new * v < 0.0:
                v_new = 0.0               # dry friction stops it rather than reversing it within a step
        self.height += v_new * dt
        self.velocity = v_new
        self._hold_or_stop()

    def _hold_or_stop(self) -> None:
        top = self.geometry.top_stop
        if self.height <= 0.0:
            self.height, self.velocity, self.at_stop = 0.0, 0.0, True
        elif self.height >= top:
            self.height, self.velocity, self.at_stop = top, 0.0, True
        else:
            self.at_stop = False

    def ticks(self) -> int:
        """Encoder count: floor of the pulley angle in counts, 0 at the bottom stop."""
        return math.floor(self.height / self.geometry.meters_per_tick)
