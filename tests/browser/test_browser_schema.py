"""The editor takes every default, bound, unit, choice and constant from the served JSON
Schema (GET /api/v1/schemas/consist), and holds no copy of its own (issue 10).

Two ways to catch a copy in web/: a schema changed on its way to the page must change what
the editor shows, and the values a new train shows must be the schema's, field by field.
"""

from __future__ import annotations

import copy
import json
import re
from typing import Any

import pytest

from engine.kernels.constants import G
from tests.browser.test_browser_dashboard import field, open_editor

pytestmark = pytest.mark.browser

SCHEMA_URL = "**/api/v1/schemas/consist"


# ---------------------------------------------------------------- the schema, read in Python


def resolve(schema: dict[str, Any], node: dict[str, Any]) -> dict[str, Any]:
    """A node with $ref, allOf and a nullable anyOf followed; its own keys win."""
    own = {k: v for k, v in node.items() if k not in ("$ref", "allOf", "anyOf")}
    out: dict[str, Any] = {}
    if "$ref" in node:
        out |= resolve(schema, schema["$defs"][node["$ref"].rsplit("/", 1)[1]])
    for part in node.get("allOf", []):
        out |= resolve(schema, part)
    branches = [b for b in node.get("anyOf", []) if b.get("type") != "null"]
    if len(branches) == 1:
        out |= resolve(schema, branches[0])
    return out | own


def node_at(schema: dict[str, Any], parts: list[str | int]) -> dict[str, Any]:
    node = resolve(schema, schema)
    units = None
    for part in parts:
        if isinstance(part, int):
            if "prefixItems" in node:
                node = resolve(schema, node["prefixItems"][part]) | (
                    {"x-unit": units[part]} if units else {}
                )
            else:
                node = resolve(schema, node["items"])
        elif part in node.get("properties", {}):
            node = resolve(schema, node["properties"][part])
        else:
            node = resolve(schema, node["additionalProperties"])
        if isinstance(node.get("x-unit"), list):
            units = node["x-unit"]
    return node


PATH_PART = re.compile(r'\[(\d+)\]|\[("(?:[^"\\]|\\.)*")\]|([^.[\]]+)')


def parse_path(path: str) -> list[str | int]:
    """'vehicles[3].brake.mass_t' -> ["vehicles", 3, "brake", "mass_t"] (web/js/core/model.js)."""
    parts: list[str | int] = []
    for index, quoted, name in PATH_PART.findall(path):
        parts.append(int(index) if index else json.loads(quoted) if quoted else name)
    return parts


def get(value: Any, parts: list[str | int]) -> Any:
    """The value at `parts`, None where there is none."""
    for part in parts:
        if isinstance(value, dict):
            value = value.get(part)
        elif isinstance(value, list) and isinstance(part, int) and part < len(value):
            value = value[part]
        else:
            return None
    return value


def shown_fields(page: Any) -> list[dict[str, Any]]:
    """Every input and select of the editor bound to a consist path, as the page shows it."""
    return page.eval_on_selector_all(
        "#view-editor input[data-path], #view-editor select[data-path]",
        """els => els.map(el => ({
            path: el.dataset.path, tag: el.tagName, type: el.type, value: el.value,
            checked: el.checked, min: el.getAttribute("min"), max: el.getAttribute("max"),
            step: el.getAttribute("step"), title: el.title,
            options: el.tagName === "SELECT" ? [...el.options].map(o => o.value) : null,
        }))""",
    )


def served_schema(api: Any) -> dict[str, Any]:
    response = api.get("/schemas/consist")
    assert response.status_code == 200
    return response.json()


def empty_train(page: Any, base_url: str) -> None:
    """The editor with a new, empty train (one locomotive), as "Empty train" makes it."""
    open_editor(page, base_url)
    page.click("#new-train")
    page.wait_for_function(
        "() => document.querySelectorAll('#vehicles-table tbody tr').length === 1"
    )


# ---------------------------------------------------------------- tests


def test_a_new_train_shows_the_schemas_defaults_and_bounds(page, server, api, console):
    """Field by field: a field with a default shows it; one without (mass, stiffness, ...)
    shows the schema example's value; every number input has the schema's bounds. A field
    with "x-display" shows both in its display unit (value × factor: 2.8e6 N/m as 2.8)."""
    schema = served_schema(api)
    sample = schema["examples"][0]
    locomotive = next(v for v in sample["vehicles"] if v["kind"] == "locomotive")
    empty_train(page, server.base_url)
    fields = shown_fields(page)
    assert len(fields) > 25
    checked_defaults = 0
    scaled = 0
    for shown in fields:
        parts = parse_path(shown["path"])
        node = node_at(schema, parts)
        if "properties" in node:
            continue  # an object's control (the brake mode, a curve's name), not a field
        if parts[:1] == ["vehicles"]:
            if parts[2] in ("name", "kind"):
                continue  # the row's own: "engine", a locomotive
            in_sample = get(locomotive, parts[2:])
        else:
            in_sample = get(sample, parts)
        default = node.get("default")
        expected = default if default is not None else in_sample
        checked_defaults += default is not None
        where = f"{shown['path']}: {shown}"
        if shown["type"] == "checkbox":
            assert shown["checked"] == expected, where
        elif shown["type"] == "number":
            factor = node.get("x-display", {}).get("factor", 1)
            scaled += factor != 1
            value = float(shown["value"]) if shown["value"] else None
            assert value == (None if expected is None else pytest.approx(expected * factor)), where
            low = node.get("minimum", node.get("exclusiveMinimum"))
            high = node.get("maximum", node.get("exclusiveMaximum"))
            bounds = [None if b is None else float(b) for b in (shown["min"], shown["max"])]
            assert bounds == [
                None if b is None else pytest.approx(b * factor) for b in (low, high)
            ], where
            assert shown["step"] == ("1" if node["type"] == "integer" else "any"), where
            assert node.get("description", "") in shown["title"], where
        else:
            assert shown["value"] == ("" if expected is None else str(expected)), where
            if shown["options"] is not None and "enum" in node:
                assert shown["options"] == node["enum"], where
    assert checked_defaults >= 10  # wave speed, rtol, friction scale, max duration, ...
    assert scaled >= 5  # the stiffnesses (kN/mm) and the friction scale (s/mm)
    console.assert_clean()


def test_the_editor_follows_a_changed_schema(page, server, api, console):
    """The schema is changed on its way to the page: a new default, new bounds, a new unit,
    a new choice and another g. The editor shows exactly those, so it holds no copy."""
    real = served_schema(api)
    changed = copy.deepcopy(real)
    defs = changed["$defs"]
    defs["BrakeSystem"]["properties"]["wave_speed_m_s"]["default"] = 123
    defs["Vehicle"]["properties"]["mass_t"]["maximum"] = 777
    defs["Vehicle"]["properties"]["mass_t"]["minimum"] = 3
    defs["Vehicle"]["properties"]["length_m"]["x-unit"] = "dm"
    defs["Scenario"]["properties"]["max_duration_s"]["default"] = 444
    defs["Scenario"]["properties"]["initial_speed_kmh"]["x-unit"] = "mph"
    defs["Solver"]["properties"]["method"]["enum"] = ["auto", "compiled"]
    defs["Vehicle"]["properties"]["kind"]["enum"] = ["locomotive", "coach", "wagon", "railcar"]
    defs["DeviceLaw"]["properties"]["elastic_n_per_m"]["x-display"] = {
        "unit": "MN/m",
        "factor": 1e-6,
    }
    del defs["CouplingDefault"]["properties"]["friction_scale_s_per_m"]["x-display"]
    changed["x-constants"]["g_m_s2"] = 10.0
    requests: list[str] = []

    def serve(route: Any) -> None:
        requests.append(route.request.url)
        route.fulfill(json=changed)

    page.route(SCHEMA_URL, serve)
    empty_train(page, server.base_url)
    assert len(requests) == 1  # fetched once, at start-up

    assert page.locator("#wave-speed").input_value() == "123"
    assert field(page, "scenario.max_duration_s").input_value() == "444"
    mass = field(page, "vehicles[0].mass_t")
    assert (mass.get_attribute("min"), mass.get_attribute("max")) == ("3", "777")
    headers = page.locator("#vehicles-table thead th").all_inner_texts()
    assert "Length [dm]" in headers and "Mass [t]" in headers
    assert field(page, "vehicles[0].length_m").get_attribute("aria-label").endswith("[dm]")
    assert (
        page.locator("label.field", has=page.locator("#initial-speed"))
        .inner_text()
        .startswith("Initial speed [mph]")
    )
    options = page.eval_on_selector_all(
        '[data-path="solver.method"] option', "els => els.map(e => e.value)"
    )
    assert options == ["auto", "compiled"]
    kinds = page.eval_on_selector_all(
        '[data-path="vehicles[0].kind"] option', "els => els.map(e => e.value)"
    )
    assert kinds == ["locomotive", "coach", "wagon", "railcar"]
    # the display unit is the schema's, per field: MN/m here, and s/m where it has none
    device_headers = page.locator("#coupling-default thead th").all_inner_texts()
    assert "elastic k [MN/m]" in device_headers and "friction k_f [kN/mm]" in device_headers
    elastic = real["examples"][0]["couplings"]["default"]["buffer"]["elastic_n_per_m"]
    shown = field(page, "couplings.default.buffer.elastic_n_per_m").input_value()
    assert float(shown) == pytest.approx(elastic * 1e-6)
    scale = field(page, "couplings.default.friction_scale_s_per_m")
    default_scale = real["$defs"]["CouplingDefault"]["properties"]["friction_scale_s_per_m"]
    assert float(scale.input_value()) == default_scale["default"]
    assert page.locator("label.field", has=scale).inner_text().startswith("Friction scale u [s/m]")

    # a new row: the schema's bounds, the example's coach for the values without a default
    page.click("#add-vehicle")
    coach = next(v for v in real["examples"][0]["vehicles"] if v["kind"] == "coach")
    new_mass = field(page, "vehicles[1].mass_t")
    assert new_mass.input_value() == f"{coach['mass_t']:g}"
    assert new_mass.get_attribute("max") == "777"

    # μ -> max force is the service's B_max = μ m g, with the engine's g: the page does not
    # compute it with a served constant (the schema's g of 10 above changes nothing)
    mu = float(field(page, "vehicles[0].brake.adhesion_coefficient").input_value())
    m = float(mass.input_value())
    page.select_option('[data-path="vehicles[0].brake"]', "force")
    force = float(field(page, "vehicles[0].brake.max_force_kn").input_value())
    assert force == pytest.approx(round(mu * m * G * 10) / 10)
    console.assert_clean()


def test_out_of_range_is_marked_by_the_schemas_bounds(page, server, api, console):
    """The browser marks a number outside the schema's range at once (:out-of-range),
    before the service's message arrives."""
    schema = served_schema(api)
    high = schema["$defs"]["Vehicle"]["properties"]["mass_t"]["maximum"]
    empty_train(page, server.base_url)
    mass = field(page, "vehicles[0].mass_t")
    mass.fill(str(high))
    assert not mass.evaluate("el => el.matches(':out-of-range')")
    mass.fill(str(high + 1))
    assert mass.evaluate("el => el.matches(':out-of-range')")
    message = page.locator('[data-error-for="vehicles[0].mass_t"]')
    message.wait_for()  # the service agrees, next to the field
    assert str(high) in message.inner_text()
    console.assert_clean()
