"""The project's exception types: one per area, each message naming the bad value."""


class VehicleDccError(Exception):
    """Base of every error this package raises on purpose; the CLI prints these without a traceback."""


class ConfigError(VehicleDccError):
    """A parameter, scenario or fault specification is missing, unknown, mistyped or out of range."""


class RoadError(VehicleDccError):
    """A road profile or road input cannot be built as asked."""


class BagError(VehicleDccError):
    """A recording cannot be written or read."""


class GraphError(VehicleDccError):
    """The ROS node graph could not be started, completed or run."""
