"""Errors of the auv_control core (no ROS imports)."""


class ConfigError(ValueError):
    """A parameter, preset or scenario breaks a rule; the message names file, key and value."""


class SingularityError(ArithmeticError):
    """A kinematic map is singular (theta at +-pi/2, Assumption 1 of the paper)."""


class BagError(RuntimeError):
    """A bag cannot be written or read."""
