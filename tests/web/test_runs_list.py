"""The runs list in a real browser: each succeeded run's plausibility warnings (issue 15)."""

from __future__ import annotations

from typing import Any

import pytest

from engine import presets

pytestmark = pytest.mark.browser


def submit_and_wait(api: Any, page: Any, consist: dict[str, Any]) -> dict[str, Any]:
    run_id = api.post("/simulations", json=consist).json()["id"]
    for _ in range(600):
        run = api.get(f"/simulations/{run_id}").json()
        if run["status"] in ("succeeded", "failed", "cancelled"):
            break
        page.wait_for_timeout(200)
    assert run["status"] == "succeeded", run
    return run


def test_runs_list_shows_each_runs_warnings(page, server, api, console, shot):
    freight = submit_and_wait(api, page, presets.load("freight-100"))
    paper = submit_and_wait(api, page, presets.load("paper"))
    warnings = freight["summary"]["warnings"]
    codes = {f["code"] for f in freight["summary"]["plausibility"]}
    # freight-100's middle buffers go solid (issue 15): the list must say so
    assert "solid" in codes and warnings
    assert paper["summary"]["warnings"] == []

    page.goto(f"{server.base_url}/#/runs")
    page.wait_for_selector(f'tr[data-run-id="{freight["id"]}"]')
    shot(page, "warnings")

    cell = page.locator(f'tr[data-run-id="{freight["id"]}"] td[data-warnings]')
    assert cell.get_attribute("data-warnings") == str(len(warnings))
    assert cell.inner_text().endswith(str(len(warnings)))
    # every message is in the tooltip, and the findings' codes are on the cell
    assert cell.get_attribute("title") == "\n".join(warnings)
    assert set(cell.get_attribute("data-codes").split()) == codes
    severe = codes & {
        "past_stroke_limit",
        "compression_above_limit",
        "tension_above_limit",
        "deceleration_above_adhesion",
    }
    assert ("severe" in cell.get_attribute("class").split()) == bool(severe)
    assert cell.inner_text().startswith("⚠") == bool(severe)

    quiet = page.locator(f'tr[data-run-id="{paper["id"]}"] td[data-warnings]')
    assert quiet.get_attribute("data-warnings") == "0"
    assert quiet.inner_text() == "none"
    assert quiet.get_attribute("title") is None
    header = page.locator("#runs-table thead th").all_inner_texts()
    assert "Warnings" in header
    console.assert_clean()
