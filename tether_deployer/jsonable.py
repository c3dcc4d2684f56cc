"""Plain JSON types from the project's records (numpy scalars and arrays inside dicts and
lists), for every command and node that writes a summary as JSON."""

from __future__ import annotations


def to_json(obj):
    """Plain JSON types from numpy scalars and arrays inside dicts and lists."""
    if isinstance(obj, dict):
        return {str(k): to_json(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_json(v) for v in obj]
    if hasattr(obj, "tolist"):
        return obj.tolist()
    return obj
