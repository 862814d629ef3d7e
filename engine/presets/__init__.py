"""Ready-made consists as JSON files next to this module (`ltdsim presets`)."""

from __future__ import annotations

import json
from importlib import resources
from typing import Any

_PACKAGE = "engine.presets"


def names() -> list[str]:
    """Names of the shipped presets, sorted (``paper``, ``freight-100``, ...)."""
    return sorted(
        entry.name.removesuffix(".json")
        for entry in resources.files(_PACKAGE).iterdir()
        if entry.name.endswith(".json")
    )


def load(name: str) -> dict[str, Any]:
    """The consist JSON of preset `name` (a fresh dict each call).

    Raises
    ------
    KeyError
        if there is no such preset.
    """
    if name not in names():
        raise KeyError(f"no preset {name!r} (available: {', '.join(names())})")
    text = resources.files(_PACKAGE).joinpath(f"{name}.json").read_text(encoding="utf-8")
    return json.loads(text)
