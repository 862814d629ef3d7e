"""The OpenAPI document tells the truth: security only as enforced, every status code a
route answers with its body's model, and real answers that conform to what it declares.

Structure: the spec of apps built with and without API keys (``create_app(...).openapi()``,
no server needed). Conformance: requests of every kind against a real app (uvicorn, the
process pool) with keys, each answer validated against the schema the spec declares for
its status and content type, by jsonschema-rs (the validator schemathesis uses) with the
spec's components as the registry.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from typing import Any

import httpx
import jsonschema_rs
import pytest

from app.main import create_app
from app.platform.settings import Settings
from tests.integration.app.conftest import small_consist, submit, wait_for

API = "/api/v1"
KEY = "openapi-key-5b21"
METHODS = ("get", "put", "post", "delete", "patch")

# Every status code each route of this module's concern answers, without API keys; with
# keys, every one but /health also answers 401 and 403. Routes not listed here (added by
# other work) are held to the general rules below only.
CODES = {
    ("get", "/health"): {200, 503},
    ("get", "/presets"): {200},
    ("get", "/presets/{name}"): {200, 404},
    ("get", "/schemas/consist"): {200, 304},
    ("post", "/simulations"): {202, 413, 422, 429, 503},
    ("get", "/simulations"): {200, 422, 503},
    ("post", "/validate"): {200, 413},
    ("get", "/simulations/{run_id}"): {200, 404, 503},
    ("delete", "/simulations/{run_id}"): {200, 204, 404, 503},
    ("get", "/simulations/{run_id}/consist"): {200, 404, 503},
    ("get", "/simulations/{run_id}/result"): {200, 404, 409, 422, 503},
    ("get", "/simulations/{run_id}/series"): {200, 404, 409, 422, 503},
    ("get", "/simulations/{run_id}/report"): {200, 404, 409, 503},
    ("post", "/simulate"): {200, 413, 422, 500, 504},
}
# 503 with Retry-After: the database is away (app.main's handler of app.platform.db.UNAVAILABLE_ERRORS);
# routes that never touch it (presets, schema, /validate, /simulate) cannot answer it.
NO_BODY = {204, 304}


def spec_of(**settings: Any) -> dict[str, Any]:
    return create_app(Settings(database_url="sqlite://", **settings)).openapi()


@pytest.fixture(scope="module")
def open_spec() -> dict[str, Any]:
    return spec_of(api_keys="")


@pytest.fixture(scope="module")
def keyed_spec() -> dict[str, Any]:
    return spec_of(api_keys=f"another-key,{KEY}")


def operations(spec: dict[str, Any]) -> Iterator[tuple[str, str, dict[str, Any]]]:
    for path, item in spec["paths"].items():
        for method in METHODS:
            if method in item:
                yield method, path, item[method]


def ref_name(content: dict[str, Any]) -> str | None:
    ref = content.get("application/json", {}).get("schema", {}).get("$ref", "")
    return ref.rsplit("/", 1)[-1] or None


# --------------------------------------------------------------------------- security


def test_without_keys_nothing_is_secured(open_spec: dict[str, Any]) -> None:
    assert "securitySchemes" not in open_spec["components"]
    assert "security" not in open_spec
    for method, path, operation in operations(open_spec):
        assert "security" not in operation, f"{method} {path}"
        assert not {"401", "403"} & set(operation["responses"]), f"{method} {path}"
        names = [p["name"].lower() for p in operation.get("parameters", [])]
        assert "authorization" not in names, f"{method} {path} asks for a header"


def test_with_keys_every_route_but_health_needs_a_bearer_key(keyed_spec: dict[str, Any]) -> None:
    schemes = keyed_spec["components"]["securitySchemes"]
    assert list(schemes) == ["HTTPBearer"]
    assert schemes["HTTPBearer"]["type"] == "http" and schemes["HTTPBearer"]["scheme"] == "bearer"
    for method, path, operation in operations(keyed_spec):
        names = [p["name"].lower() for p in operation.get("parameters", [])]
        assert "authorization" not in names, f"{method} {path}: a scheme, not a header parameter"
        if path == f"{API}/health":
            assert "security" not in operation
            assert not {"401", "403"} & set(operation["responses"])
            continue
        assert operation.get("security") == [{"HTTPBearer": []}], f"{method} {path}"
        responses = operation["responses"]
        assert ref_name(responses["401"]["content"]) == "ErrorMessage", f"{method} {path}"
        assert ref_name(responses["403"]["content"]) == "ErrorMessage", f"{method} {path}"
        assert "WWW-Authenticate" in responses["401"]["headers"]


# --------------------------------------------------------------------------- codes and bodies


@pytest.mark.parametrize("keys", [False, True], ids=["open", "api-keys"])
def test_every_route_documents_exactly_its_codes(
    keys: bool, open_spec: dict[str, Any], keyed_spec: dict[str, Any]
) -> None:
    spec = keyed_spec if keys else open_spec
    documented = {
        (method, path.removeprefix(API)): {int(code) for code in operation["responses"]}
        for method, path, operation in operations(spec)
    }
    for route, codes in CODES.items():
        expected = codes | ({401, 403} if keys and route != ("get", "/health") else set())
        assert documented.get(route) == expected, route


@pytest.mark.parametrize("keys", [False, True], ids=["open", "api-keys"])
def test_every_response_declares_its_body(
    keys: bool, open_spec: dict[str, Any], keyed_spec: dict[str, Any]
) -> None:
    """Every answer but 204/304 has a body schema; every 422 is the ValidationProblem the
    service sends; every other refusal of the routes above is an ErrorMessage (health's
    503 is the health report)."""
    spec = keyed_spec if keys else open_spec
    schemas = spec["components"]["schemas"]
    assert "HTTPValidationError" not in schemas and "ValidationError" not in schemas
    assert "HTTPValidationError" not in json.dumps(spec)
    for method, path, operation in operations(spec):
        route = (method, path.removeprefix(API))
        for code, response in operation["responses"].items():
            where = f"{method} {path} {code}"
            assert response.get("description"), where
            if int(code) in NO_BODY:
                assert "content" not in response, where
                continue
            content = response.get("content", {})
            assert content and all("schema" in media for media in content.values()), where
            if code == "429" or (code == "503" and path != f"{API}/health"):
                assert "Retry-After" in response["headers"], where
            if code == "422":
                assert ref_name(content) == "ValidationProblem", where
            elif int(code) >= 400 and route in CODES:
                want = "HealthPublic" if route == ("get", "/health") else "ErrorMessage"
                assert ref_name(content) == want, where


def test_the_422_model_is_what_the_service_sends(open_spec: dict[str, Any]) -> None:
    schemas = open_spec["components"]["schemas"]
    problem = schemas["ValidationProblem"]
    assert problem["required"] == ["detail"]
    issue = schemas["ValidationIssue"]
    assert set(issue["properties"]) == {"loc", "path", "msg"}
    assert sorted(issue["required"]) == ["loc", "msg", "path"]
    assert schemas["ErrorMessage"]["properties"]["detail"]["type"] == "string"


def test_validate_accepts_any_body(open_spec: dict[str, Any]) -> None:
    """ "A consist, or anything": a generated client types the body as the consist model,
    and no body is outside the schema (the route answers 200 to every one)."""
    body = open_spec["paths"][f"{API}/validate"]["post"]["requestBody"]
    assert body["required"] is False
    assert list(body["content"]) == ["application/json"]
    schema = body["content"]["application/json"]["schema"]
    assert schema == {"anyOf": [{"$ref": "#/components/schemas/ConsistModel"}, {}]}
    for path in ("/simulations", "/simulate"):
        body = open_spec["paths"][f"{API}{path}"]["post"]["requestBody"]
        assert body["required"] is True
        assert body["content"]["application/json"]["schema"]["$ref"].endswith("/ConsistModel")


def test_consist_bodies_state_this_instances_limits() -> None:
    spec = spec_of(max_vehicles=30, max_simulated_s=120, sync_max_vehicles=7)
    queued = spec["paths"][f"{API}/simulations"]["post"]
    assert queued["x-service-limits"]["max_vehicles"] == 30
    assert queued["x-service-limits"]["max_simulated_s"] == 120
    assert "at most 30 vehicles, 120 s" in queued["requestBody"]["description"]
    now = spec["paths"][f"{API}/simulate"]["post"]
    assert now["x-service-limits"]["max_vehicles"] == 7
    assert now["x-service-limits"]["max_simulated_s"] == 120  # below the sync default 300


def test_links_lead_from_a_new_run_to_the_operations_on_it(open_spec: dict[str, Any]) -> None:
    links = open_spec["paths"][f"{API}/simulations"]["post"]["responses"]["202"]["links"]
    targets = set()
    for link in links.values():
        assert link["parameters"] == {"run_id": "$response.body#/id"}
        pointer = link["operationRef"].removeprefix("#/paths/")
        encoded_path, method = pointer.rsplit("/", 1)
        path = encoded_path.replace("~1", "/").replace("~0", "~")
        assert method in open_spec["paths"][path], link["operationRef"]
        targets.add((method, path.removeprefix(API)))
    assert {
        ("get", "/simulations/{run_id}"),
        ("get", "/simulations/{run_id}/result"),
        ("get", "/simulations/{run_id}/series"),
        ("delete", "/simulations/{run_id}"),
    } <= targets


# --------------------------------------------------------------------------- real answers


@pytest.fixture(scope="module")
def app_settings(tmp_path_factory: pytest.TempPathFactory) -> Settings:
    return Settings(
        database_url=f"sqlite:///{tmp_path_factory.mktemp('openapi') / 'ltdsim.sqlite'}",
        workers=1,
        api_keys=f"another-key,{KEY}",
        max_vehicles=20,
        max_body_bytes=100_000,
        max_concurrent_per_client=2,
        # a consist named "slow N" takes N s of wall time (tests/support/slow_task.py)
        worker_task="tests.support.slow_task:simulate",
    )


class Conformance:
    """Validates answers against the spec the server itself serves."""

    def __init__(self, spec: dict[str, Any]):
        self.spec = spec
        self.registry = jsonschema_rs.Registry([("urn:spec", spec)])
        self.seen: set[tuple[str, str, int]] = set()

    def check(self, response: httpx.Response, path: str) -> httpx.Response:
        method = response.request.method.lower()
        operation = self.spec["paths"][f"{API}{path}"][method]
        code = response.status_code
        declared = operation["responses"].get(str(code))
        assert declared is not None, f"{method} {path}: {code} is not documented"
        self.seen.add((method, path, code))
        if code in NO_BODY:
            assert not response.content
            return response
        media = response.headers["content-type"].split(";")[0]
        assert media in declared["content"], f"{method} {path} {code}: {media}"
        if media == "application/json":
            schema = {"$ref": "urn:spec#/" + self._pointer(declared["content"][media]["schema"])}
            validator = jsonschema_rs.Draft202012Validator(schema, registry=self.registry)
            errors = [e.message for e in validator.iter_errors(response.json())]
            assert not errors, f"{method} {path} {code}: {errors}\n{response.text[:2000]}"
        return response

    def _pointer(self, schema: dict[str, Any]) -> str:
        """A JSON pointer into the spec for the declared schema (inline ones are found by
        their own place)."""
        if "$ref" in schema:
            return schema["$ref"].removeprefix("#/")
        for pointer, value in _walk(self.spec, ""):
            if value is schema:
                return pointer.removeprefix("/")
        raise AssertionError("schema not in the spec")


def _walk(node: Any, pointer: str) -> Iterator[tuple[str, Any]]:
    yield pointer, node
    if isinstance(node, dict):
        for key, value in node.items():
            yield from _walk(value, f"{pointer}/{str(key).replace('~', '~0').replace('/', '~1')}")
    elif isinstance(node, list):
        for index, value in enumerate(node):
            yield from _walk(value, f"{pointer}/{index}")


@pytest.fixture(scope="module")
def keyed(base_url: str) -> Iterator[httpx.Client]:
    headers = {"Authorization": f"Bearer {KEY}"}
    with httpx.Client(base_url=base_url, headers=headers, timeout=60) as http:
        yield http


@pytest.fixture(scope="module")
def conformance(keyed: httpx.Client) -> Conformance:
    return Conformance(keyed.get("/openapi.json").json())


def test_the_served_spec_is_this_instances(conformance: Conformance) -> None:
    assert "securitySchemes" in conformance.spec["components"]


def test_real_answers_conform_to_their_declared_models(
    keyed: httpx.Client, client: httpx.Client, conformance: Conformance
) -> None:
    ok = conformance.check
    run = f"{API}/simulations"

    ok(client.get(f"{API}/health"), "/health")
    ok(client.get(f"{API}/presets"), "/presets")  # no key: 401
    ok(client.get(f"{API}/presets", headers={"Authorization": "Bearer nope"}), "/presets")
    ok(keyed.get(f"{API}/presets"), "/presets")
    ok(keyed.get(f"{API}/presets/paper"), "/presets/{name}")
    ok(keyed.get(f"{API}/presets/nope"), "/presets/{name}")
    etag = ok(keyed.get(f"{API}/schemas/consist"), "/schemas/consist").headers["etag"]
    ok(keyed.get(f"{API}/schemas/consist", headers={"If-None-Match": etag}), "/schemas/consist")

    ok(keyed.post(f"{API}/validate", content=b"not json"), "/validate")
    ok(keyed.post(f"{API}/validate", json=small_consist(3)), "/validate")
    ok(keyed.post(f"{API}/validate", json={"name": "x" * 200_000}), "/validate")  # 413

    ok(keyed.post(run, json={"vehicles": []}), "/simulations")  # 422
    ok(keyed.post(run, content=b"{"), "/simulations")  # 422, unreadable
    ok(keyed.post(run, json={"name": "x" * 200_000}), "/simulations")  # 413
    ok(keyed.get(run, params={"limit": 0}), "/simulations")  # 422, query
    created = ok(keyed.post(run, json=small_consist(3, name="conforms")), "/simulations")
    one = f"{run}/{wait_for(keyed, created.json()['id'])['id']}"
    ok(keyed.get(run), "/simulations")
    ok(keyed.get(one), "/simulations/{run_id}")
    for path in ("", "/consist", "/result", "/series", "/report"):
        ok(keyed.get(f"{run}/nope{path}"), f"/simulations/{{run_id}}{path}")  # 404
    ok(keyed.get(f"{one}/consist"), "/simulations/{run_id}/consist")
    ok(keyed.get(f"{one}/result"), "/simulations/{run_id}/result")
    ok(keyed.get(f"{one}/result", params={"series": "true"}), "/simulations/{run_id}/result")
    ok(keyed.get(f"{one}/result", params={"series": "perhaps"}), "/simulations/{run_id}/result")
    ok(keyed.get(f"{one}/series"), "/simulations/{run_id}/series")
    ok(keyed.get(f"{one}/series", params={"format": "csv"}), "/simulations/{run_id}/series")
    ok(keyed.get(f"{one}/series", params={"couplings": "99"}), "/simulations/{run_id}/series")
    ok(keyed.get(f"{one}/report"), "/simulations/{run_id}/report")

    # Two slow runs fill this client's quota: the third is 429; unfinished, they have no
    # result (409); a DELETE cancels them (200), then deletes them (204).
    slow = [
        submit(keyed, small_consist(2, name="slow 20", speed_kmh=40.0 + k))["id"] for k in (0, 1)
    ]
    ok(keyed.post(run, json=small_consist(2, speed_kmh=61.0)), "/simulations")  # 429
    for path in ("result", "series", "report"):
        ok(keyed.get(f"{run}/{slow[0]}/{path}"), f"/simulations/{{run_id}}/{path}")
    for run_id in slow:
        ok(keyed.delete(f"{run}/{run_id}"), "/simulations/{run_id}")  # 200, cancelled
        ok(keyed.delete(f"{run}/{run_id}"), "/simulations/{run_id}")  # 204
    ok(keyed.delete(f"{run}/{slow[0]}"), "/simulations/{run_id}")  # 404

    ok(keyed.post(f"{API}/simulate", json=small_consist(2)), "/simulate")
    ok(keyed.post(f"{API}/simulate", json={"vehicles": "two"}), "/simulate")  # 422
    ok(keyed.post(f"{API}/simulate", json={"name": "x" * 200_000}), "/simulate")  # 413
    ok(keyed.post(f"{API}/simulate", json=small_consist(2, name="solver error")), "/simulate")

    # What this exercised, so that a route losing one of its answers is noticed: every
    # code of every route (401 and 403 once, on /presets: the same dependency answers them
    # everywhere). Not reached here: the 503s (the database away, as tests/integration/app/test_faults.py
    # makes it) and /simulate's 504 (LTDSIM_RUN_TIMEOUT_S); their models are checked in the
    # spec's structure above.
    expected = {(method, path, code) for (method, path), codes in CODES.items() for code in codes}
    expected |= {("get", "/presets", 401), ("get", "/presets", 403)}
    expected -= {(m, p, c) for m, p, c in expected if c == 503} | {("post", "/simulate", 504)}
    missing = expected - conformance.seen
    assert not missing, sorted(missing)
