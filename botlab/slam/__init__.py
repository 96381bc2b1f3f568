"""SLAM: occupancy-grid mapping and Monte Carlo localization with numba kernels.

SlamCore (core.py) is the algorithm; SlamNode (node.py) wires it to LCM channels.
"""

from botlab.slam.odometry_buffer import PoseBuffer
from botlab.slam.params import SlamMode, SlamParams
from botlab.slam.scan import Scan, ScanError

__all__ = ["PoseBuffer", "Scan", "ScanError", "SlamMode", "SlamParams"]
