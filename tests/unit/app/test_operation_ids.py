"""The operation ids of the OpenAPI document are the route functions' names, and these are
the contract a generated client programs against (`client.create_simulation(...)`): the
list below changes only by a deliberate edit (issue #25). A new route adds its line here."""

from __future__ import annotations

from app.main import create_app
from app.platform.settings import Settings

OPERATIONS = {
    ("get", "/api/v1/health"): "health",
    ("get", "/api/v1/presets"): "list_presets",
    ("get", "/api/v1/presets/{name}"): "get_preset",
    ("get", "/api/v1/schemas/consist"): "get_consist_schema",
    ("post", "/api/v1/trains"): "create_train",
    ("get", "/api/v1/trains"): "list_trains",
    ("get", "/api/v1/trains/{train_id}"): "get_train",
    ("patch", "/api/v1/trains/{train_id}"): "update_train",
    ("delete", "/api/v1/trains/{train_id}"): "delete_train",
    ("get", "/api/v1/trains/{train_id}/versions"): "list_versions",
    ("post", "/api/v1/trains/{train_id}/versions"): "save_version",
    ("get", "/api/v1/trains/{train_id}/versions/{number}"): "get_version",
    ("post", "/api/v1/simulations"): "create_simulation",
    ("get", "/api/v1/simulations"): "list_simulations",
    ("post", "/api/v1/validate"): "validate_consist",
    ("patch", "/api/v1/simulations/{run_id}"): "update_simulation",
    ("get", "/api/v1/simulations/{run_id}"): "get_simulation",
    ("delete", "/api/v1/simulations/{run_id}"): "delete_simulation",
    ("get", "/api/v1/simulations/{run_id}/consist"): "get_simulation_consist",
    ("get", "/api/v1/simulations/{run_id}/result"): "get_simulation_result",
    ("post", "/api/v1/simulate"): "simulate_now",
    ("post", "/api/v1/studies"): "create_study",
    ("get", "/api/v1/studies"): "list_studies",
    ("get", "/api/v1/studies/{study_id}"): "get_study",
    ("delete", "/api/v1/studies/{study_id}"): "delete_study",
    ("post", "/api/v1/studies/{study_id}/cancel"): "cancel_study",
    ("get", "/api/v1/studies/{study_id}/runs"): "get_study_runs",
    ("post", "/api/v1/studies/{study_id}/runs/{index}/simulation"): "open_study_run",
    ("get", "/api/v1/simulations/{run_id}/series"): "get_simulation_series",
    ("get", "/api/v1/simulations/{run_id}/maxima"): "get_simulation_maxima",
    ("get", "/api/v1/simulations/{run_id}/report"): "get_simulation_report",
    ("post", "/api/v1/previews/trip"): "preview_trip",
    ("post", "/api/v1/previews/brake-effort"): "preview_brake_effort",
}


def _operations(settings: Settings) -> dict[tuple[str, str], str]:
    spec = create_app(settings).openapi()
    return {
        (method, path): operation["operationId"]
        for path, item in spec["paths"].items()
        for method, operation in item.items()
    }


def test_operation_ids_are_the_route_names_and_stay_as_they_are(tmp_path):
    settings = Settings(database_url=f"sqlite:///{tmp_path / 'x.sqlite'}")
    assert _operations(settings) == OPERATIONS


def test_operation_ids_are_unique_and_the_same_with_api_keys(tmp_path):
    ids = list(OPERATIONS.values())
    assert len(ids) == len(set(ids))
    settings = Settings(
        database_url=f"sqlite:///{tmp_path / 'x.sqlite'}", api_keys="k-0123456789abcdef"
    )
    assert _operations(settings) == OPERATIONS
