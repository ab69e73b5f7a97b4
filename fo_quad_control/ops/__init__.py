"""Operators the laws are built from: D^beta, RBF networks, the Eq. 15 inversion, the jit switch."""
