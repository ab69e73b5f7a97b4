"""Bringup of the node graph: domain lease, parameter files, processes or one composed process."""
