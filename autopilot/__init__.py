"""rov-l1 autopilot: the extended-L1 depth controller and the vehicle process around it."""

__version__ = "0.1.0"
