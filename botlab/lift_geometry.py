"""The MBot's fork lift, its dimensions in one place: read by the bridge, the simulator, the cubes and the behaviours.

The team report's elevator: a belt-driven carriage with level forks on the control
board's third motor (index 2), about 125 mm of travel from a bottom stop. Heights
are of the forks' top surface above the floor, which is 0 at the bottom stop (the
forks then lie flat on the floor and slide under a cube).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

#: The control board's motor (and encoder) index of the lift: mbot_motor_pwm_t.pwm[2], mbot_encoders_t.ticks[2].
LIFT_MOTOR_INDEX = 2


@dataclass(frozen=True)
class LiftGeometry:
    """Drive train, travel and forks. Robot-frame x is forward from the wheel axle centre."""

    ticks_per_rev: float = 1440.0    # encoder counts per pulley turn (48 counts x 30:1 gearmotor)
    pulley_radius: float = 0.00637   # m: GT2 20-tooth pulley (40 mm of belt per turn)
    top_stop: float = 0.130          # m: the hard stop at the top of the elevator
    soft_min: float = 0.0            # m: commands below are clamped (the bottom stop is 0)
    soft_max: float = 0.125          # m: commands above are clamped (the report's ~125 mm of travel)
    fork_base_x: float = 0.100       # m: the carriage face, where the forks start (the body's front)
    fork_length: float = 0.060       # m: forks reach from fork_base_x to fork_base_x + fork_length
    fork_half_width: float = 0.022   # m: the outer edges of the two tines, from the centre line
    fork_thickness: float = 0.004    # m: a fork under a cube lifts it by its top surface

    @property
    def meters_per_tick(self) -> float:
        return 2.0 * math.pi * self.pulley_radius / self.ticks_per_rev

    def height_of(self, ticks: float, home_ticks: float) -> float:
        """Fork height (m) for an encoder count, given the count at the bottom stop."""
        return (ticks - home_ticks) * self.meters_per_tick

    def clamp(self, height: float) -> float:
        return min(self.soft_max, max(self.soft_min, height))


LIFT = LiftGeometry()
