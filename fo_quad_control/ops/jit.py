"""The project's one compiler switch: numba's ``njit``, applied on first use.

Every compiled function is written on Python floats with ``math`` functions, the same
operations in the same order as the scalar code it mirrors; numba compiles it without
fast-math (no reassociation, no fused multiply-add), so compiled and interpreted give
the same bits.  ``error_model="numpy"``: a division by zero gives inf/nan like the
arrays do, not an exception.

``jit(fn)`` returns a stand-in; numba is imported, and every function marked so far is
compiled, only when one of them is first called.  Processes that never call one (the
plant, reference and recorder nodes, the LQR and FOPID controllers) never load numba
(about 60 MiB of memory each).  Compiling rebinds each stand-in's module-level names to
the compiled function, so compiled functions call each other directly; mark callees
before their callers.  Without numba the plain functions run.
"""

from __future__ import annotations

from typing import Any, Callable, List

__all__ = ["jit", "compiled"]

_MARKED: List["_Lazy"] = []
_STATE = {"done": False, "numba": None}


class _Lazy:
    """A function to be compiled by numba when first called."""

    def __init__(self, fn: Callable[..., Any]):
        self.py_func = fn
        self.target: Callable[..., Any] = None  # type: ignore[assignment]
        self.__name__ = getattr(fn, "__name__", "fn")
        self.__doc__ = fn.__doc__

    def __call__(self, *args):
        if self.target is None:
            _compile_all()
        return self.target(*args)


def _compile_all() -> None:
    """Hand every marked function not yet compiled to numba; rebind its module-level names."""
    if _STATE["numba"] is None:
        try:
            from numba import njit as _njit
        except ImportError:  # pragma: no cover - numba is a dependency
            _njit = None
        _STATE["numba"] = _njit
    njit = _STATE["numba"]
    for lazy in _MARKED:
        if lazy.target is not None:
            continue
        target = lazy.py_func if njit is None else njit(cache=True, error_model="numpy", fastmath=False,
                                                        nogil=True)(lazy.py_func)
        lazy.target = target
        g = lazy.py_func.__globals__
        for name, value in list(g.items()):
            if value is lazy:
                g[name] = target
    _STATE["done"] = True


def jit(fn: Callable[..., Any]) -> _Lazy:
    """Mark ``fn`` for compilation on first use (see the module docstring)."""
    lazy = _Lazy(fn)
    _MARKED.append(lazy)
    if _STATE["done"]:   # the others are compiled already: this one at once, too
        _compile_all()
    return lazy


def compiled() -> bool:
    """Whether the marked functions run compiled (compiling them now if need be)."""
    _compile_all()
    return _STATE["numba"] is not None
