"""System parts a test needs (PostgreSQL, Chromium, Docker): skip on a laptop, fail in CI."""

from __future__ import annotations

import os

import pytest


def in_ci() -> bool:
    """True under CI (CI=true): there every part is installed first, so none may be missing."""
    return os.environ.get("CI", "").lower() in ("1", "true", "yes")


def require(part_available: bool, why: str) -> None:
    """Skip the calling test when a system part is missing, or fail it under CI."""
    if part_available:
        return
    if in_ci():
        pytest.fail(f"missing under CI=true: {why}", pytrace=False)
    pytest.skip(why)
