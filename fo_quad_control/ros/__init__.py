"""The controller nodes: ``position_controller`` and ``attitude_controller``."""
