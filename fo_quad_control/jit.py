"""The project's one compiler switch: numba's ``njit`` when installed, else plain Python.

Every compiled function is written on Python floats with ``math`` functions, the same
operations in the same order as the scalar code it mirrors; numba compiles it without
fast-math (no reassociation, no fused multiply-add), so compiled and interpreted give
the same bits.  ``error_model="numpy"``: a division by zero gives inf/nan like the
arrays do, not an exception.
"""

from __future__ import annotations

__all__ = ["jit", "COMPILED"]

try:  # pragma: no cover - numba is a dependency; the fallback keeps the package importable
    from numba import njit as _njit

    def jit(fn):
        """Compile ``fn`` (cached on disk next to the module)."""
        return _njit(cache=True, error_model="numpy", fastmath=False, nogil=True)(fn)

    COMPILED = True
except ImportError:  # pragma: no cover
    def jit(fn):
        return fn

    COMPILED = False
