"""JSON as the project writes it: readable by a strict parser.

Python's ``json`` writes ``NaN`` and ``Infinity`` by default, which is not JSON: ``jq``, browsers
and most other languages refuse the whole document.  Everything the project writes as JSON (the
``--json`` outputs, ``results.json``, node status strings) goes through :func:`strict_json`.
"""

from __future__ import annotations

import json
import math
from typing import Any, List

__all__ = ["strict_json"]


def _clean(v: Any, path: str, found: List[str]) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        found.append(f"{path or 'value'}: {v}")
        return None
    if isinstance(v, dict):
        return {k: _clean(x, f"{path}.{k}" if path else str(k), found) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_clean(x, f"{path}[{i}]", found) for i, x in enumerate(v)]
    if hasattr(v, "item") and hasattr(v, "dtype") and getattr(v, "ndim", 1) == 0:   # numpy scalars
        return _clean(v.item(), path, found)
    if hasattr(v, "tolist") and hasattr(v, "dtype"):   # numpy arrays
        return _clean(v.tolist(), path, found)
    return v


def strict_json(obj: Any, **kwargs: Any) -> str:
    """``json.dumps`` of ``obj`` with every non-finite number written as null.

    So that the reason is not lost, a dict gains a ``non_finite`` key listing where each one was
    (``rmse: inf``, say); a list of dicts (several bags) gets one in each dict that had any.
    ``kwargs`` go to ``json.dumps`` (``indent``, ``default``).
    """
    if isinstance(obj, (list, tuple)) and obj and all(isinstance(x, dict) for x in obj):
        items = []
        for x in obj:
            found: List[str] = []
            c = _clean(x, "", found)
            if found:
                c["non_finite"] = found
            items.append(c)
        return json.dumps(items, allow_nan=False, **kwargs)
    found = []
    out = _clean(obj, "", found)
    if found and isinstance(out, dict):
        out["non_finite"] = found
    return json.dumps(out, allow_nan=False, **kwargs)
