"""A Python RPLidar A1/A2/A3 driver: the serial protocol, scan assembly into LIDAR messages, the driver loop."""

from botlab.lidar.assembly import ScanAssembler, lidar_message
from botlab.lidar.device import NotAnRPLidar, PortLost, RPLidarDevice, open_serial
from botlab.lidar.driver import LidarDriver, LidarDriverParams
from botlab.lidar.protocol import DeviceInfo, Health, ProtocolError
from botlab.lidar.stream import Measurement, ScanStream

__all__ = [
    "DeviceInfo", "Health", "LidarDriver", "LidarDriverParams", "Measurement", "NotAnRPLidar", "PortLost",
    "ProtocolError", "RPLidarDevice", "ScanAssembler", "ScanStream", "lidar_message", "open_serial",
]
