"""The serial bridge to the MBot control board: framing, wheel control, odometry."""
