"""The control laws: shared cascade pieces, LQR, FOPID and RBF-ADFOBC."""
