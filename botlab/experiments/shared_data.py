"""Where the team's shared data sits for benchmarks and experiments: `../shared` beside the checkout.

One place for that path, so library code never guesses it; users pass their own
paths on the command line, and these are only the defaults of benches and checks.
"""

from __future__ import annotations

from pathlib import Path

#: the shared folder next to the repository checkout (absent on a user's fresh clone)
SHARED = Path(__file__).resolve().parents[2].parent / "shared"
DATA = SHARED / "data"
#: the A* cases `botlab plan test` and `botlab bench plan` run by default
ASTAR_CASES = DATA / "astar"
#: the drive-square sweep log the slam and logs benches read by default
DRIVE_SQUARE_LOG = DATA / "botlab_logs" / "sweep_drive_square_10mx10m_5cm.log"
#: AprilTag pictures with reference corners for `botlab bench vision`
APRILTAG_PICTURES = DATA / "vision" / "apriltag"
