"""Versions of the bench's parts, for the status reply and every run's record."""

from __future__ import annotations

from functools import cache
from importlib import metadata

_PARTS = ("losbench", "mujoco", "python-can", "eclipse-zenoh", "cantools", "numpy")


@cache
def versions() -> dict[str, str]:
    out = {}
    for name in _PARTS:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out
