"""The project's one family of errors.

Every error fo_quad raises on purpose derives from :class:`FoQuadError`; the command
line and the nodes' ``run_node`` catch that base once and exit with status 2, printing
the message, which names the field, file or topic at fault.  Each subclass is also a
:class:`ValueError`, so callers that catch bad values generically keep working.
"""

from __future__ import annotations

__all__ = ["FoQuadError", "ConfigError", "BagError", "BatchError", "GraphError"]


class FoQuadError(Exception):
    """Base of every error fo_quad raises on purpose."""


class ConfigError(FoQuadError, ValueError):
    """A configuration value is invalid; the message names the field, value and allowed range."""


class BagError(FoQuadError, ValueError):
    """A bag cannot be read or holds too little to analyse."""


class BatchError(FoQuadError, ValueError):
    """The runs asked for cannot share one batch (a setting differs between them)."""


class GraphError(FoQuadError, RuntimeError):
    """The node graph cannot start or run (a missing executable, a refused domain, a dead node)."""
