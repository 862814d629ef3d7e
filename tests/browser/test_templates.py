"""The editor's vehicle templates kept by the service, and the brake effort as a share of
the weight (issue 15), in a real browser.

Templates: the list of "Insert N copies of" is GET /trains?kind=template (the built-in ones
made from the presets at start-up, and the engineers' own); the selection is saved as a new
template, renamed and deleted there. Brake effort: B_max = mu*m*g (engine.model.brakes, paper
eq. 4), so B/(m*g) in % is 100*mu exactly, and the kN follow from the mass.
"""

from __future__ import annotations

import time
from typing import Any

import httpx
import pytest

from app.platform.settings import Settings
from app.trains import service as trains_service
from app.trains import store as trains
from app.trains import templates
from engine import presets
from engine.kernels.constants import G
from tests.browser.test_browser_dashboard import field, load_preset, open_editor
from tests.browser.test_bulk_edit import draft, selected_rows

BUILT_IN = {"loaded-wagon", "empty-wagon", "locomotive", "freight-locomotive", "coach"}


# ---------------------------------------------------------------- the seeding, without a browser


def test_built_in_templates_are_made_from_the_presets_once(tmp_path):
    from app.platform import db

    settings = Settings(data_dir=tmp_path)
    engine = db.make_engine(settings.effective_database_url)
    db.upgrade(engine)
    sessions = db.make_sessionmaker(engine)
    with sessions() as session:
        seeded = set(templates.seed_builtin_templates(session, settings=settings))
    assert seeded >= BUILT_IN
    with sessions() as session:  # a second start stores nothing again
        assert templates.seed_builtin_templates(session, settings=settings) == []
        items, total = trains.list_trains(session, kind="template", limit=50, offset=0, sort="name")
        assert total == len(seeded)
        assert all(e.latest.number == 1 and "built-in" in e.tags for e in items)
        # every locomotive class of every shipped preset is a template (mass, length, brake,
        # traction, dynamic brake; not the name, the resistance or a remote unit's role)
        classes = {
            templates.locomotive_class(v)
            for e in items
            for v in trains.get_train(session, train_id=e.train.id).latest.consist["vehicles"]
            if v["kind"] == "locomotive"
        }
        for name in presets.names():
            for v in presets.load(name)["vehicles"]:
                if v["kind"] == "locomotive":
                    assert templates.locomotive_class(v) in classes, (name, v["name"])
        # each is its preset's vehicle, as it is there (the empty wagon: at the stated tare)
        freight = presets.load("freight-100")
        wagon = next(v for v in freight["vehicles"] if v["kind"] == "wagon")
        loaded = trains.get_train(session, train_id="loaded-wagon").latest.consist
        assert loaded["vehicles"] == [wagon]
        assert loaded["couplings"]["default"] == freight["couplings"]["default"]
        empty = trains.get_train(session, train_id="empty-wagon")
        assert empty.latest.consist["vehicles"][0]["mass_t"] == templates.EMPTY_WAGON_TARE_T
        assert "assumption" in empty.train.description
        paper_engine = presets.load("paper")["vehicles"][0]
        assert trains.get_train(session, train_id="locomotive").latest.consist["vehicles"] == [
            paper_engine
        ]
        # one deleted comes back at the next start; one renamed is kept as it is
        assert trains.delete_train(session, train_id="coach")
        patch = trains_service.read_patch({"name": "my loaded wagon"})
        trains.update_train(session, train_id="loaded-wagon", patch=patch)
        assert templates.seed_builtin_templates(session, settings=settings) == ["coach"]
        assert trains.get_train(session, train_id="loaded-wagon").train.name == "my loaded wagon"
    engine.dispose()


# ---------------------------------------------------------------- in the browser


def template_options(page: Any) -> dict[str, str]:
    """The templates of "Insert N copies of": option value (the train id) -> its text."""
    page.wait_for_selector('#insert-source optgroup[label="templates"] option', state="attached")
    return dict(
        page.eval_on_selector_all(
            '#insert-source optgroup[label="templates"] option',
            "els => els.map(e => [e.value, e.textContent])",
        )
    )


def wait_toast(page: Any, text: str) -> None:
    page.wait_for_function(
        "t => document.getElementById('toast').textContent.includes(t)", arg=text
    )


@pytest.mark.browser
def test_templates_come_from_the_service_and_saved_ones_survive_a_restart(
    own_page, own_server, shot
):
    page, console = own_page
    base = own_server.base_url
    with httpx.Client(base_url=f"{base}/api/v1") as api:
        served = api.get("/trains", params={"kind": "template", "limit": 100}).json()
    served_ids = {t["id"] for t in served["items"]}
    assert served_ids >= BUILT_IN

    open_editor(page, base)
    load_preset(page, "freight-100")
    options = template_options(page)
    assert set(options) == served_ids  # the service's list, nothing of the page's own
    wagon = next(v for v in presets.load("freight-100")["vehicles"] if v["kind"] == "wagon")
    assert options["loaded-wagon"] == f"loaded wagon — {wagon['mass_t']} t, {wagon['length_m']:g} m"
    empty = page.locator('#insert-source option[value="empty-wagon"]')
    assert "assumption" in empty.get_attribute("title")

    # the selection (wagon 3, made lighter) kept as a template of the service
    field(page, "vehicles[3].mass_t").fill("61.5")
    field(page, "vehicles[3].mass_t").press("Tab")
    page.click('[data-row-head="3"]')
    page.click("#save-template")
    assert page.locator("#template-what").inner_text() == "vehicle 4 as"
    page.fill("#template-name", "part-loaded wagon")
    page.fill("#template-description", "wagon 3 at 61.5 t")
    page.fill("#template-tags", "wagon, mine")
    page.click("#template-save-confirm")
    wait_toast(page, "Saved template")
    with httpx.Client(base_url=f"{base}/api/v1") as api:
        mine = api.get("/trains", params={"kind": "template", "tag": "mine"}).json()["items"]
        assert [t["name"] for t in mine] == ["part-loaded wagon"]
        own_id = mine[0]["id"]
        stored = api.get(f"/trains/{own_id}").json()["latest"]["consist"]
    assert [v["mass_t"] for v in stored["vehicles"]] == [61.5]
    assert stored["couplings"]["overrides"] == [] and stored["brake_system"]["valve_vehicle"] == 1
    assert page.locator("#insert-source").input_value() == own_id  # ready to insert

    # after a reload, and after a restart of the service, it is listed again
    page.reload()
    page.wait_for_selector("#vehicles-table tbody tr")
    assert own_id in template_options(page)
    page.goto("about:blank")
    own_server.restart()
    open_editor(page, base)
    options = template_options(page)
    assert set(options) == served_ids | {own_id}
    assert options[own_id] == "part-loaded wagon — 61.5 t, 15 m"

    # ten copies of it at the end: named on from the train's wagons, the template's values
    before = len(draft(page)["vehicles"])
    page.click("#select-none")
    page.select_option("#insert-source", own_id)
    page.fill("#insert-count", "10")
    page.get_by_role("button", name="Insert 10 copies of a part-loaded wagon").click()
    vehicles = draft(page)["vehicles"]
    assert len(vehicles) == before + 10
    added = vehicles[before:]
    assert [v["name"] for v in added] == [f"wagon {k}" for k in range(101, 111)]
    assert all({**v, "name": "wagon 3"} == stored["vehicles"][0] for v in added)
    assert selected_rows(page) == list(range(before, before + 10))
    shot(page, "ten-copies")

    # renamed and deleted in "Your templates"; the built-in ones are not offered there
    page.click("#manage-templates")
    item = page.locator(f'#own-templates li[data-template-id="{own_id}"]')
    assert page.locator("#own-templates li").count() == 1
    item.get_by_label("new name of template part-loaded wagon").fill("half wagon")
    item.get_by_role("button", name="rename template part-loaded wagon").click()
    wait_toast(page, "Renamed template")
    assert template_options(page)[own_id].startswith("half wagon — ")
    page.once("dialog", lambda d: d.accept())
    page.get_by_role("button", name="delete template half wagon").click()
    wait_toast(page, "Deleted template")
    assert set(template_options(page)) == served_ids
    with httpx.Client(base_url=f"{base}/api/v1") as api:
        assert api.get(f"/trains/{own_id}").status_code == 404


def settled(read: Any, expected: float, *, rel: float = 0.0, abs: float = 0.0) -> float:
    """`read()` as a number once it equals `expected` within rel/abs (the page shows what
    the service converts when it answers: a few ms), else the last value read, after 5 s."""
    deadline = time.monotonic() + 5.0
    while True:
        text = read()
        try:
            value = float(text.split()[0].replace(",", ""))
        except (ValueError, IndexError):
            value = float("nan")
        if value == pytest.approx(expected, rel=rel, abs=abs) or time.monotonic() > deadline:
            return value
        time.sleep(0.02)


@pytest.mark.browser
def test_brake_effort_in_percent_of_weight_and_kn(page, server, console, shot):
    """B/(m*g) [%] = 100*mu exactly (B_max = mu*m*g, paper eq. 4), and the kN from the mass,
    as the service converts them (POST /previews/brake-effort): the page has no formula."""
    g = G  # the engine's g, which the service converts with
    requests: list[Any] = []
    page.on(
        "request",
        lambda r: requests.append(r.post_data_json) if "previews/brake-effort" in r.url else None,
    )
    open_editor(page, server.base_url)
    load_preset(page, "paper")
    percent = page.locator('[data-brake-percent="1"]')
    coach = presets.load("paper")["vehicles"][1]
    coach_mu = coach["brake"]["adhesion_coefficient"]
    assert float(percent.input_value()) == pytest.approx(100 * coach_mu, rel=1e-12)
    kn = settled(
        lambda: page.locator('[data-brake-other="1"]').inner_text(),
        coach_mu * coach["mass_t"] * g,
        abs=0.05,
    )
    assert kn == pytest.approx(coach_mu * coach["mass_t"] * g, abs=0.05)
    # the whole table in one request, each distinct vehicle once
    first = requests[0]["vehicles"]
    assert {"mass_t": coach["mass_t"], "adhesion_coefficient": coach_mu} in first
    assert len(first) == len({str(v) for v in first})

    # 15 % typed: the JSON's adhesion coefficient is 0.15 at once, its input says so, the kN follow
    percent.fill("15")
    coach = draft(page)["vehicles"][1]
    assert coach["brake"] == {"enabled": True, "adhesion_coefficient": 0.15}
    assert field(page, "vehicles[1].brake.adhesion_coefficient").input_value() == "0.15"
    kn = 0.15 * coach["mass_t"] * g  # t*m/s^2 = kN
    other = settled(lambda: page.locator('[data-brake-other="1"]').inner_text(), kn, abs=0.05)
    assert other == pytest.approx(kn, abs=0.05)

    # a vehicle given a max force (converted from its mu by the service, to 0.1 kN)
    coach2 = draft(page)["vehicles"][2]
    page.select_option('[data-path="vehicles[2].brake"]', "force")
    page.wait_for_function(
        "() => (JSON.parse(localStorage.getItem('ltdsim.draft')).vehicles[2].brake || {}).max_force_kn"
    )
    mu2 = coach2["brake"]["adhesion_coefficient"]
    assert draft(page)["vehicles"][2]["brake"]["max_force_kn"] == round(
        mu2 * coach2["mass_t"] * g, 1
    )
    # % typed writes the force at its mass, exactly
    page.locator('[data-brake-percent="2"]').fill("12.5")
    page.wait_for_function(
        "() => Math.abs(JSON.parse(localStorage.getItem('ltdsim.draft')).vehicles[2].brake"
        f".max_force_kn - {0.125 * coach2['mass_t'] * g}) < 1e-6"
    )
    coach2 = draft(page)["vehicles"][2]
    assert "adhesion_coefficient" not in coach2["brake"]
    # to 12 significant digits, as the page writes every number (schema.clean)
    assert coach2["brake"]["max_force_kn"] == pytest.approx(0.125 * coach2["mass_t"] * g, rel=1e-11)
    # and the other way: a force typed shows its % of the weight and its mu
    field(page, "vehicles[2].brake.max_force_kn").fill("46.1")
    expected = 100 * 46.1 / (coach2["mass_t"] * g)
    shown = settled(
        lambda: page.locator('[data-brake-percent="2"]').input_value(), expected, rel=1e-5
    )
    # shown to six significant digits
    assert shown == pytest.approx(expected, rel=1e-5)
    page.wait_for_function(
        "() => document.querySelector('[data-brake-other=\"2\"]').textContent.trim() === 'μ = 0.1'"
    )  # 46.1 kN on 47 t

    # a heavier vehicle: the kN of its mu follow its mass, its % stays
    field(page, "vehicles[1].mass_t").fill("60")
    other = settled(
        lambda: page.locator('[data-brake-other="1"]').inner_text(), 0.15 * 60 * g, abs=0.05
    )
    assert other == pytest.approx(0.15 * 60 * g, abs=0.05)
    assert float(percent.input_value()) == 15

    # out of the model's range (mu <= 0.5): the page says so in words, the JSON keeps 0.15
    percent.fill("80")
    assert draft(page)["vehicles"][1]["brake"]["adhesion_coefficient"] == 0.15
    page.wait_for_selector("text=enter a brake force per weight above 0 and up to 50 %")
    shot(page, "brake-percent")


@pytest.mark.browser
def test_a_brake_switch_answered_late_does_not_undo_a_later_choice(page, server, console):
    """The service's answer to a mode switch (POST /previews/brake-effort) is written only
    if the row is as it was when asked: switched μ -> force and back to μ before the answer
    comes, the vehicle keeps its μ and stays μ; a % typed and then a new mass likewise."""
    open_editor(page, server.base_url)
    load_preset(page, "paper")
    held: list[Any] = []
    page.route("**/previews/brake-effort", lambda route: held.append(route))
    # a mass the page has no conversion for yet: the switch must ask the service (held)
    field(page, "vehicles[2].mass_t").fill("48.5")
    before = draft(page)["vehicles"][2]["brake"]
    page.select_option('[data-path="vehicles[2].brake"]', "force")
    deadline = time.monotonic() + 5
    while len(held) < 2 and time.monotonic() < deadline:
        page.wait_for_timeout(20)
    assert len(held) == 2, "the row's hint and the switch asked the service"
    page.select_option('[data-path="vehicles[2].brake"]', "mu")
    for route in held:
        route.continue_()
    page.unroute("**/previews/brake-effort")
    page.wait_for_timeout(500)  # the late answer arrives, and must be dropped
    assert draft(page)["vehicles"][2]["brake"] == before
    assert page.locator('[data-path="vehicles[2].brake"]').input_value() == "mu"
    # and the row's hint came once the service answered: the kN of its μ at 48.5 t
    mu = before["adhesion_coefficient"]
    kn = settled(
        lambda: page.locator('[data-brake-other="2"]').inner_text(), mu * 48.5 * G, abs=0.05
    )
    assert kn == pytest.approx(mu * 48.5 * G, abs=0.05)

    # a force row: a % typed, then the mass changed before the answer: the mass stands and
    # the force is not the one of the old mass
    page.select_option('[data-path="vehicles[3].brake"]', "force")
    field(page, "vehicles[3].brake.max_force_kn").wait_for()
    force = draft(page)["vehicles"][3]["brake"]["max_force_kn"]
    held.clear()
    page.route("**/previews/brake-effort", lambda route: held.append(route))
    page.locator('[data-brake-percent="3"]').fill("14")
    deadline = time.monotonic() + 5
    while not held and time.monotonic() < deadline:
        page.wait_for_timeout(20)
    field(page, "vehicles[3].mass_t").fill("52")
    for route in held:
        route.continue_()
    page.unroute("**/previews/brake-effort")
    page.wait_for_timeout(500)
    coach = draft(page)["vehicles"][3]
    assert coach["mass_t"] == 52 and coach["brake"]["max_force_kn"] == force
    console.assert_clean()
