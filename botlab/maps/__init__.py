"""Occupancy grids: the OccupancyGrid type and its GridFrame (the one world <-> cell rule), `.map` files, images and ROS map_server export."""

from botlab.maps.errors import MapFormatError
from botlab.maps.frame import GridFrame
from botlab.maps.grid import OccupancyGrid
from botlab.maps.images import grid_to_image, grid_to_gray, read_image_map, save_png
from botlab.maps.ros_map import read_ros_map, read_ros_yaml, write_ros_map
from botlab.maps.mapfile import format_map, read_map, write_map

__all__ = [
    "GridFrame", "MapFormatError", "OccupancyGrid", "format_map", "grid_to_gray", "grid_to_image", "read_image_map",
    "read_map", "read_ros_map", "read_ros_yaml", "save_png", "write_map", "write_ros_map",
]
