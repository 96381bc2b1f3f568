"""Importers for real-world datasets (CARMEN logs) into LCM logs botlab replays."""

from botlab.datasets.carmen import (
    CarmenError,
    CarmenLog,
    ConversionResult,
    convert_carmen,
    read_carmen,
    sensor_from_log,
)

__all__ = ["CarmenError", "CarmenLog", "ConversionResult", "convert_carmen", "read_carmen", "sensor_from_log"]
