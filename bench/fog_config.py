"""FOG model configurations on disk: the gyro a rate-table run measured, for the plant to simulate.

A configuration is a JSON object: ``"schema": "losbench.fog_config"``, ``"version": 1``,
``"params"`` (every field of `plant_sim.fog.FogParams`, SI units, field names as in the class)
and a free ``"provenance"`` object (where the numbers came from: the run, its record, the fit
quality). Missing fields keep the class's defaults; unknown fields, wrong types and values the
model refuses are errors naming the file and the field.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

from plant_sim.fog import FogParams, TemperatureParams

SCHEMA = "losbench.fog_config"
VERSION = 1


class FogConfigError(ValueError):
    """A configuration that cannot be read; str() is ``"<file>: <field>: <reason>"``."""


def params_to_dict(params: FogParams) -> dict[str, Any]:
    d = dataclasses.asdict(params)
    for k, v in d.items():
        if isinstance(v, tuple):
            d[k] = [list(x) if isinstance(x, tuple) else x for x in v]
    return d


def params_from_dict(raw: Any, where: str = "params") -> FogParams:
    if not isinstance(raw, dict):
        raise FogConfigError(f"{where}: must be an object, got {type(raw).__name__}")
    names = {f.name for f in dataclasses.fields(FogParams)}
    unknown = sorted(set(raw) - names)
    if unknown:
        raise FogConfigError(
            f"{where}.{unknown[0]}: unknown FOG parameter; known: {', '.join(sorted(names))}"
        )
    kw = dict(raw)
    try:
        if "temperature" in kw:
            t = kw["temperature"]
            if not isinstance(t, dict):
                raise FogConfigError(f"{where}.temperature: must be an object")
            kw["temperature"] = TemperatureParams(**t)
        if "bi_correlation_times_s" in kw:
            kw["bi_correlation_times_s"] = tuple(kw["bi_correlation_times_s"])
        for name, value in kw.items():
            if isinstance(value, bool) and name != "quantization_carry":
                raise FogConfigError(f"{where}.{name}: must be a number, not a boolean")
        return FogParams(**kw)
    except FogConfigError:
        raise
    except (TypeError, ValueError) as exc:
        raise FogConfigError(f"{where}: {exc}") from None


def save_fog_config(
    path: str | Path, params: FogParams, provenance: dict[str, Any] | None = None
) -> Path:
    path = Path(path)
    doc = {
        "schema": SCHEMA,
        "version": VERSION,
        "params": params_to_dict(params),
        "provenance": provenance or {},
    }
    path.write_text(json.dumps(doc, indent=2) + "\n")
    return path


def load_fog_config(path: str | Path) -> FogParams:
    path = Path(path)
    try:
        doc = json.loads(path.read_text())
    except FileNotFoundError:
        raise FogConfigError(f"{path}: no such file") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise FogConfigError(f"{path}: not JSON: {exc}") from None
    if not isinstance(doc, dict) or doc.get("schema") != SCHEMA:
        raise FogConfigError(f'{path}: schema: want "{SCHEMA}"')
    if doc.get("version") != VERSION:
        raise FogConfigError(f"{path}: version: want {VERSION}, got {doc.get('version')!r}")
    extra = sorted(set(doc) - {"schema", "version", "params", "provenance"})
    if extra:
        raise FogConfigError(f"{path}: {extra[0]}: unknown member")
    try:
        return params_from_dict(doc.get("params", {}))
    except FogConfigError as exc:
        raise FogConfigError(f"{path}: {exc}") from None
