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
import math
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
    for name in _INT_FIELDS:
        if name in kw and (isinstance(kw[name], bool) or not isinstance(kw[name], int)):
            raise FogConfigError(f"{where}.{name}: must be a whole number, got {kw[name]!r}")
    if "quantization_carry" in kw and not isinstance(kw["quantization_carry"], bool):
        raise FogConfigError(f"{where}.quantization_carry: must be true or false")
    try:
        if "temperature" in kw:
            t = kw["temperature"]
            if not isinstance(t, dict):
                raise FogConfigError(f"{where}.temperature: must be an object")
            for name, value in t.items():  # TemperatureParams checks nothing itself
                if name in _TEMPERATURE_FIELDS and not _finite_number(value):
                    raise FogConfigError(
                        f"{where}.temperature.{name}: must be a finite number, got {value!r}"
                    )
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
    except OverflowError:  # an integer beyond the float range, where the model wants a float
        raise FogConfigError(f"{where}: a number is out of the float range") from None


_INT_FIELDS = ("bi_processes_per_decade", "filter_order")
_TEMPERATURE_FIELDS = frozenset(f.name for f in dataclasses.fields(TemperatureParams))


def _finite_number(value: Any) -> bool:
    if isinstance(value, bool) or not isinstance(value, int | float):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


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
        doc = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise FogConfigError(f"{path}: no such file") from None
    except OSError as exc:  # a directory, no permission, a name too long
        raise FogConfigError(f"{path}: cannot read: {exc.strerror or exc}") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise FogConfigError(f"{path}: not JSON: {exc}") from None
    except RecursionError:
        raise FogConfigError(f"{path}: not JSON: nested too deeply") from None
    except ValueError as exc:  # a NUL in the path
        raise FogConfigError(f"{path}: cannot read: {exc}") from None
    if not isinstance(doc, dict) or doc.get("schema") != SCHEMA:
        raise FogConfigError(f'{path}: schema: want "{SCHEMA}"')
    if type(doc.get("version")) is not int or doc["version"] != VERSION:  # not true, not 1.0
        raise FogConfigError(f"{path}: version: want {VERSION}, got {doc.get('version')!r}")
    extra = sorted(set(doc) - {"schema", "version", "params", "provenance"})
    if extra:
        raise FogConfigError(f"{path}: {extra[0]}: unknown member")
    try:
        return params_from_dict(doc.get("params", {}))
    except FogConfigError as exc:
        raise FogConfigError(f"{path}: {exc}") from None
