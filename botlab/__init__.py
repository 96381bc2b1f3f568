"""botlab: the MBot autonomy stack in Python, on LCM."""

__version__ = "0.1.0"
