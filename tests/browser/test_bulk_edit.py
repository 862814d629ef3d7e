"""Bulk editing of the vehicle table, engineering units and the editor's own messages
(issue 15): select rows as in a file manager, set a field for all of them, fill down, paste a
column from a spreadsheet, insert N copies of a vehicle or a template; fields shown in the
unit of the schema's "x-display" while the JSON keeps its SI unit."""

from __future__ import annotations

import json
import re
from typing import Any

import pytest

from engine import presets
from tests.browser.test_browser_dashboard import field, load_preset, open_editor, set_duration

pytestmark = pytest.mark.browser


# ---------------------------------------------------------------- page helpers


def selected_rows(page: Any) -> list[int]:
    """The selected rows (0-based), as the table marks them; the tick boxes must agree."""
    rows = page.eval_on_selector_all(
        "#vehicles-table tbody tr",
        "trs => trs.map(tr => [Number(tr.dataset.row), tr.classList.contains('selected'),"
        " tr.querySelector('[data-select]').checked])",
    )
    assert all(marked == ticked for _, marked, ticked in rows), rows
    return [k for k, marked, _ in rows if marked]


def column(page: Any, key: str) -> list[str]:
    """The shown values of one vehicle field, front to rear."""
    return page.eval_on_selector_all(
        f'#vehicles-table [data-path$="].{key}"]', "els => els.map(e => e.value)"
    )


def draft(page: Any) -> dict[str, Any]:
    """The consist JSON the editor holds (its draft in localStorage), as it would be posted."""
    return json.loads(page.evaluate("localStorage.getItem('ltdsim.draft')"))


def wait_for_toast(page: Any, start: str) -> str:
    page.wait_for_function(
        "text => document.getElementById('toast').textContent.startsWith(text)", arg=start
    )
    return page.locator("#toast").inner_text()


def paste_into(page: Any, path: str, text: str) -> None:
    """A paste of `text` into the input at `path`, as from the clipboard (Ctrl+V)."""
    field(page, path).evaluate(
        """(el, text) => {
            el.focus();
            const data = new DataTransfer();
            data.setData("text/plain", text);
            el.dispatchEvent(new ClipboardEvent("paste",
                {clipboardData: data, bubbles: true, cancelable: true}));
        }""",
        text,
    )


# ---------------------------------------------------------------- tests


def test_one_action_sets_the_mass_of_100_wagons(page, server, api, console, shot):
    """freight-100: every wagon selected by kind, one Set, and the posted train has the new
    mass in t for the 100 wagons and the locomotive's unchanged; Ctrl+Enter runs it."""
    open_editor(page, server.base_url)
    load_preset(page, "freight-100")
    page.select_option("#select-kind", "wagon")
    assert selected_rows(page) == list(range(1, 101))
    assert page.locator("#selection-count").inner_text() == "100 selected: 2–101"
    page.select_option("#bulk-field", "mass_t")
    page.fill("#bulk-value", "62,5")  # a decimal comma, as a European engineer types it
    page.click("#bulk-set")
    assert wait_for_toast(page, "mass [t] set to 62.5 for 100 vehicle(s)")
    assert column(page, "mass_t") == ["120"] + ["62.5"] * 100
    assert selected_rows(page) == list(range(1, 101))  # kept for the next edit
    shot(page, "set")

    set_duration(page, 2)
    with page.expect_request(
        lambda r: r.method == "POST" and r.url.endswith("/api/v1/simulations")
    ) as request:
        page.keyboard.press("Control+Enter")  # the run shortcut of the help text
    posted = request.value.post_data_json
    assert [v["mass_t"] for v in posted["vehicles"]] == [120] + [62.5] * 100
    page.wait_for_url(re.compile(r"#/runs/[^/]+$"))
    run_id = page.url.rsplit("#/runs/", 1)[1]
    stored = api.get(f"/simulations/{run_id}/consist").json()
    assert [v["mass_t"] for v in stored["vehicles"]][1:] == [62.5] * 100
    page.goto("about:blank")  # the results of 100 couplings need not be drawn
    console.assert_clean()


def test_help_text_names_the_run_shortcut(page, server, console):
    open_editor(page, server.base_url)
    page.click("#editor-help summary")
    help_text = page.locator("#editor-help").inner_text()
    assert "Ctrl+Enter" in help_text and "Shift+click" in help_text
    assert "Ctrl+Enter" in page.locator("#run-button").get_attribute("title")
    console.assert_clean()


def test_click_shift_click_and_ctrl_click_select_rows(page, server, console):
    open_editor(page, server.base_url)
    load_preset(page, "paper")
    page.click('[data-row-head="2"]')
    page.click('[data-row-head="6"]', modifiers=["Shift"])
    assert selected_rows(page) == [2, 3, 4, 5, 6]
    page.click('[data-row-head="4"]', modifiers=["ControlOrMeta"])  # takes it out
    assert selected_rows(page) == [2, 3, 5, 6]
    assert page.locator("#selection-count").inner_text() == "4 selected: 3–4, 6–7"
    # the range starts from the vehicle clicked last and replaces the selection
    page.click('[data-row-head="8"]', modifiers=["Shift"])
    assert selected_rows(page) == [4, 5, 6, 7, 8]
    page.click('[data-row-head="0"]', modifiers=["Shift", "ControlOrMeta"])  # adds 0..4
    assert selected_rows(page) == list(range(0, 9))
    # a plain click selects one vehicle alone
    page.click('[data-row-head="9"]')
    assert selected_rows(page) == [9]
    # the tick boxes toggle; with Shift they tick the range from the last one clicked
    page.click('[data-select="1"]')
    assert selected_rows(page) == [1, 9]
    page.click('[data-select="4"]', modifiers=["Shift"])
    assert selected_rows(page) == [1, 2, 3, 4, 9]
    everything = page.locator("#select-all")
    assert everything.evaluate("el => el.indeterminate")
    everything.check()
    assert selected_rows(page) == list(range(11))
    page.click("#select-none")
    assert selected_rows(page) == []
    assert page.locator("#remove-selected").is_disabled()
    # the selection is not lost when a row or the whole editor is drawn anew
    page.click('[data-row-head="3"]')
    page.click('[data-row-head="5"]', modifiers=["Shift"])
    field(page, "vehicles[4].brake.enabled").uncheck()  # its row
    assert selected_rows(page) == [3, 4, 5]
    page.check("#show-resistance")  # more columns: everything
    assert selected_rows(page) == [3, 4, 5]
    console.assert_clean()


def test_fill_down_copies_the_first_selected_row(page, server, console):
    open_editor(page, server.base_url)
    load_preset(page, "paper")
    field(page, "vehicles[2].mass_t").fill("55")
    field(page, "vehicles[2].brake.adhesion_coefficient").fill("0.09")
    page.click('[data-row-head="2"]')
    page.click('[data-row-head="5"]', modifiers=["Shift"])
    page.select_option("#bulk-field", "mass_t")
    page.click("#fill-down")
    assert wait_for_toast(page, "mass [t] of vehicle 3 (55) filled down into 3 vehicle(s)")
    assert column(page, "mass_t") == ["120", "47", "55", "55", "55", "55"] + ["47"] * 5
    page.select_option("#bulk-field", "brake.adhesion_coefficient")
    page.click("#fill-down")
    mu = [v["brake"]["adhesion_coefficient"] for v in draft(page)["vehicles"]]
    assert mu == [0.11, 0.11] + [0.09] * 4 + [0.11] * 5
    # a field the first row does not have (its brake is given as a force) is refused
    page.select_option('[data-path="vehicles[2].brake"]', "force")
    # the force is the service's B_max of its mu (POST /previews/brake-effort): wait for it
    field(page, "vehicles[2].brake.max_force_kn").wait_for()
    page.click('[data-row-head="2"]')
    page.click('[data-row-head="3"]', modifiers=["Shift"])
    page.select_option("#bulk-field", "brake.adhesion_coefficient")
    page.click("#fill-down")
    message = page.locator("#bulk-message")
    assert message.inner_text() == "vehicle 3 has a max brake force: fill down that field instead"
    assert draft(page)["vehicles"][3]["brake"]["adhesion_coefficient"] == 0.09
    console.assert_clean()


def test_paste_a_column_from_a_spreadsheet(page, server, console, shot):
    open_editor(page, server.base_url)
    load_preset(page, "paper")
    page.click("#paste-box summary")
    page.select_option("#paste-field", "mass_t")
    page.click('[data-row-head="2"]')  # the start follows the selection
    assert page.locator("#paste-start").input_value() == "3"
    page.click('[data-row-head="4"]')
    page.fill("#paste-start", "3")
    # as a spreadsheet copies a column (with its last line break), one cell a row copied
    # across (tabs), decimal commas
    page.fill("#paste-text", "50\n51,5\r\n52\t53\n")
    page.click("#paste-column")
    assert wait_for_toast(page, "Pasted 4 value(s) into mass [t]: vehicles 3–6")
    assert column(page, "mass_t")[1:7] == ["47", "50", "51.5", "52", "53", "47"]
    assert selected_rows(page) == [2, 3, 4, 5]
    assert page.locator("#paste-text").input_value() == ""
    masses = [v["mass_t"] for v in draft(page)["vehicles"]]
    assert masses[2:6] == [50, 51.5, 52, 53]

    # a cell that is no mass changes nothing, and says what to type, in words
    page.fill("#paste-text", "60\nabc\n70")
    page.click("#paste-column")
    message = page.locator("#paste-message")
    assert message.inner_text() == (
        'mass [t]: vehicle 4 ("abc"): enter a number from 1 to 1000 t. Nothing was changed'
    )
    assert [v["mass_t"] for v in draft(page)["vehicles"]] == masses
    # more cells than rows below the start: nothing changed either
    page.fill("#paste-start", "9")
    page.fill("#paste-text", "1\n2\n3\n4")
    page.click("#paste-column")
    assert "train ends at vehicle 11 (3 row(s)); nothing was changed" in message.inner_text()
    assert [v["mass_t"] for v in draft(page)["vehicles"]] == masses

    # straight into a cell: the lines go down that column from its row, and names too
    paste_into(page, "vehicles[7].length_m", "20\n21,5\n22\n")
    assert wait_for_toast(page, "Pasted 3 value(s) into length [m]: vehicles 8–10")
    assert [v["length_m"] for v in draft(page)["vehicles"]][6:11] == [26.4, 20, 21.5, 22, 26.4]
    paste_into(page, "vehicles[1].name", "first\tsecond")
    assert column(page, "name")[:4] == ["engine", "first", "second", "coach 3"]
    # a single value is the input's own paste
    paste_into(page, "vehicles[1].mass_t", "48")
    assert [v["mass_t"] for v in draft(page)["vehicles"]][1] == 47
    shot(page, "pasted")
    console.assert_clean()


def test_insert_copies_of_a_template_or_the_selection(page, server, api, console):
    freight = presets.load("freight-100")
    wagon = next(v for v in freight["vehicles"] if v["kind"] == "wagon")
    open_editor(page, server.base_url)
    load_preset(page, "paper")
    options = page.eval_on_selector_all(
        "#insert-source option", "els => els.map(e => [e.value, e.textContent])"
    )
    assert options[0] == ["selected", "the selected vehicles"]
    templates = dict(options[1:])
    assert set(templates) >= {"loaded-wagon", "empty-wagon", "locomotive", "coach"}
    assert templates["loaded-wagon"] == (
        f"loaded wagon — {wagon['mass_t']} t, {wagon['length_m']:g} m"
    )
    assert page.locator("#insert-copies").is_disabled()  # nothing selected to copy

    # five loaded wagons (from the freight-100 preset) at the end: nothing is selected
    page.select_option("#insert-source", "loaded-wagon")
    assert page.locator("#insert-where").inner_text() == "at the end"
    page.fill("#insert-count", "5")
    page.get_by_role("button", name="Insert 5 copies of a loaded wagon").click()
    vehicles = draft(page)["vehicles"]
    assert len(vehicles) == 16
    assert [v["name"] for v in vehicles[11:]] == [f"wagon {k}" for k in range(1, 6)]
    assert all({**v, "name": wagon["name"]} == wagon for v in vehicles[11:])
    assert selected_rows(page) == list(range(11, 16))  # ready for the next bulk edit
    assert page.evaluate("document.activeElement.dataset.path") == "vehicles[11].name"

    # after the selection: two copies of coaches 1 and 2, as a block, after vehicle 3
    page.click('[data-row-head="1"]')
    page.click('[data-row-head="2"]', modifiers=["Shift"])
    page.select_option("#insert-source", "selected")
    assert page.locator("#insert-where").inner_text() == "after vehicle 3"
    page.fill("#insert-count", "2")
    page.click("#insert-copies")
    names = [v["name"] for v in draft(page)["vehicles"]]
    assert names[:8] == [
        "engine",
        "coach 1",
        "coach 2",
        "coach 11",
        "coach 12",
        "coach 13",
        "coach 14",
        "coach 3",
    ]
    assert selected_rows(page) == [3, 4, 5, 6]

    # the empty wagon says what the page assumed of it
    empty = page.locator('#insert-source option[value="empty-wagon"]')
    assert "assumption" in empty.get_attribute("title")
    page.select_option("#insert-source", "empty-wagon")
    page.click("#select-none")
    page.click("#insert-copies")
    last = draft(page)["vehicles"][-1]
    assert last["kind"] == "wagon" and last["mass_t"] < wagon["mass_t"]
    console.assert_clean()


def test_stiffness_is_shown_and_typed_in_kn_per_mm(page, server, api, console):
    """The schema's x-display: 2.8e6 N/m shows as 2.8 kN/mm, bounds too; typing 3 writes 3e6."""
    schema = api.get("/schemas/consist").json()
    law = schema["$defs"]["DeviceLaw"]["properties"]["elastic_n_per_m"]
    assert law["x-display"] == {"unit": "kN/mm", "factor": 1e-6}
    open_editor(page, server.base_url)
    load_preset(page, "freight-100")
    elastic = field(page, "couplings.default.buffer.elastic_n_per_m")
    assert elastic.input_value() == "2.8"
    assert (elastic.get_attribute("min"), elastic.get_attribute("max")) == ("0.01", "10000")
    assert "kN/mm" in elastic.get_attribute("title")
    headers = page.locator("#coupling-default thead th").all_inner_texts()
    assert "elastic k [kN/mm]" in headers and "solid stiffness [kN/mm]" in headers
    assert field(page, "couplings.default.buffer.solid_stiffness_n_per_m").input_value() == "100"
    scale = field(page, "couplings.default.friction_scale_s_per_m")
    assert scale.input_value() == "10"
    friction_label = page.locator("label.field", has=scale).inner_text()
    assert friction_label.startswith("Friction scale u [s/mm]")

    elastic.fill("3")
    assert draft(page)["couplings"]["default"]["buffer"]["elastic_n_per_m"] == 3e6
    elastic.fill("2.8")  # and back, without float noise in the JSON
    assert draft(page)["couplings"]["default"]["buffer"]["elastic_n_per_m"] == 2800000
    scale.fill("0.5")
    assert draft(page)["couplings"]["default"]["friction_scale_s_per_m"] == 500

    # an override's empty field shows the default it inherits, in the same unit
    page.click("#add-override")
    inherited = field(page, "couplings.overrides[0].buffer.elastic_n_per_m")
    assert inherited.get_attribute("placeholder") == "2.8"
    inherited.fill("4.5")
    assert draft(page)["couplings"]["overrides"][0]["buffer"] == {"elastic_n_per_m": 4.5e6}

    # Davis a in kN, kept in N
    page.check("#show-resistance")
    assert "a [kN]" in page.locator("#vehicles-table thead th").all_inner_texts()
    field(page, "vehicles[1].resistance.a_n").fill("1.2")
    assert draft(page)["vehicles"][1]["resistance"]["a_n"] == 1200

    # out of range, in the shown unit and plain words
    elastic.fill("0.001")
    message = page.locator('[data-error-for="couplings.default.buffer.elastic_n_per_m"]')
    assert message.inner_text().endswith(": enter a number from 0.01 to 10000 kN/mm")
    console.assert_clean()


def test_numbers_are_shown_without_float_noise(page, server, console, tmp_path):
    consist = presets.load("paper")
    consist["vehicles"][1]["mass_t"] = 47.00000000000001
    consist["vehicles"][2]["length_m"] = 26.400000000000002
    consist["couplings"]["default"]["draw_gear"]["elastic_n_per_m"] = 5460000.000000001
    saved = tmp_path / "noisy.json"
    saved.write_text(json.dumps(consist), encoding="utf-8")
    open_editor(page, server.base_url)
    page.set_input_files("#import-json", str(saved))
    wait_for_toast(page, "Imported noisy.json")
    assert draft(page)["vehicles"][1]["mass_t"] == 47.00000000000001  # the JSON as it was
    assert field(page, "vehicles[1].mass_t").input_value() == "47"
    assert field(page, "vehicles[2].length_m").input_value() == "26.4"
    assert field(page, "couplings.default.draw_gear.elastic_n_per_m").input_value() == "5.46"
    console.assert_clean()


def test_the_pages_own_messages_are_plain_words(page, server, console):
    """What the page says of a bad input names what to type, never a regex or a type name,
    and stays when the service's check (which speaks of types) comes back."""
    open_editor(page, server.base_url)
    load_preset(page, "paper")
    mass = field(page, "vehicles[3].mass_t")
    message = page.locator('[data-error-for="vehicles[3].mass_t"]')
    with page.expect_response("**/api/v1/validate"):
        mass.fill("")
    page.wait_for_timeout(100)  # the check's answer applied
    assert message.inner_text() == "Vehicle 4 (coach 3) · mass [t]: enter a number from 1 to 1000 t"
    summary = page.locator("#editor-errors").inner_text()
    assert "enter a number from 1 to 1000 t" in summary
    assert not re.search(r"got|null|string|pattern|\\S", summary), summary

    mass.fill("")
    mass.press_sequentially("1e")  # not a number: the input's value is empty
    assert message.inner_text().endswith(": enter a number from 1 to 1000 t")

    name = field(page, "vehicles[3].name")
    with page.expect_response("**/api/v1/validate"):
        name.fill("  ")
    page.wait_for_timeout(100)
    name_message = page.locator('[data-error-for="vehicles[3].name"]')
    assert name_message.inner_text() == "Vehicle 4 · name: enter a name"

    valve = field(page, "brake_system.valve_vehicle")
    valve.fill("1.5")
    assert (
        page.locator('[data-error-for="brake_system.valve_vehicle"]')
        .inner_text()
        .endswith(": enter a whole number of at least 1")
    )
    # the bulk tools say it the same way
    page.click('[data-row-head="1"]')
    page.select_option("#bulk-field", "mass_t")
    page.fill("#bulk-value", "heavy")
    page.click("#bulk-set")
    assert page.locator("#bulk-message").inner_text() == "mass [t]: enter a number from 1 to 1000 t"
    page.select_option("#bulk-field", "length_m")
    page.fill("#bulk-value", "60")
    page.press("#bulk-value", "Enter")
    assert page.locator("#bulk-message").inner_text() == "length [m]: enter a number from 2 to 50 m"
    console.assert_clean()


def test_start_from_keeps_the_train_on_screen(page, server, console):
    open_editor(page, server.base_url)
    load_preset(page, "freight-100")
    assert page.locator("#preset-select").input_value() == "freight-100"
    page.click("#add-vehicle")  # an edit that draws the editor anew
    assert page.locator("#preset-select").input_value() == "freight-100"
    page.reload()  # the draft is kept, and so is the preset it came from
    page.wait_for_selector("#vehicles-table tbody tr")
    assert page.locator("#preset-select").input_value() == "freight-100"
    console.assert_clean()


def test_an_inline_error_does_not_widen_its_column(page, server, console):
    open_editor(page, server.base_url)
    load_preset(page, "paper")

    def widths() -> list[float]:
        return page.eval_on_selector_all(
            "#vehicles-table thead th", "els => els.map(e => e.getBoundingClientRect().width)"
        )

    before = widths()
    field(page, "vehicles[3].mass_t").fill("-5")
    page.locator('[data-error-for="vehicles[3].mass_t"]').wait_for()
    assert widths() == pytest.approx(before, abs=0.5)
    console.assert_clean()


def test_a_long_train_uses_the_windows_height(page, server, console, shot):
    """freight-100's table is a window tall (not an 11-row box) and its header stays in
    view as it scrolls; a re-render keeps its scroll position."""
    open_editor(page, server.base_url)
    load_preset(page, "freight-100")
    box = page.locator("#vehicles-scroll")
    height = box.evaluate("el => el.clientHeight")
    assert height > 0.85 * 800 - 60, height
    box.evaluate("el => { el.scrollTop = 1500; }")
    top, head = box.evaluate(
        "el => [el.getBoundingClientRect().top,"
        " el.querySelector('thead th').getBoundingClientRect().top]"
    )
    assert head == pytest.approx(top, abs=2)
    # drawn anew (clicked where it is: Playwright's own click would scroll the page to it)
    page.locator("#show-resistance").evaluate("el => el.click()")
    assert page.locator("#vehicles-table thead th", has_text="a [kN]").count() == 1
    assert box.evaluate("el => el.scrollTop") == pytest.approx(1500, abs=2)
    shot(page, "scrolled")
    console.assert_clean()
