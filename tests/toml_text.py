"""TOML text of a dict of scene values for the tests (scalars, lists, tables, inline tables; nan and inf)."""
from __future__ import annotations

import json
import math


def value_text(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf") if math.isinf(value) else repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return json.dumps(value)  # a JSON string is a TOML basic string, except for rare escapes (then invalid TOML)
    if isinstance(value, list):
        return "[" + ", ".join(value_text(v) for v in value) + "]"
    return "{ " + ", ".join(f"{json.dumps(k)} = {value_text(v)}" for k, v in value.items()) + " }"


def dumps(data: dict) -> str:
    lines = []
    for key, value in data.items():
        if not isinstance(value, dict):
            lines.append(f"{json.dumps(key)} = {value_text(value)}")
    for key, value in data.items():
        if isinstance(value, dict):
            lines.append(f"[{json.dumps(key)}]")
            lines += [f"{json.dumps(k)} = {value_text(v)}" for k, v in value.items()]
    return "\n".join(lines) + "\n"
