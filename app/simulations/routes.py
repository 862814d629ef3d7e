"""Simulation runs: submit, list, poll, cancel/delete, and read their results and series."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, HTTPException, Query, Request, Response, status
from starlette.concurrency import run_in_threadpool

from app.platform.consist_input import decode_json, read_body
from app.platform.deps import ClientDep, ManagerDep, SessionDep, SettingsDep
from app.platform.errors import DATABASE_UNAVAILABLE, Responses, error, invalid
from app.platform.fields import TAG_MAX, TAGS_MAX
from app.platform.jobs.executor import RunFailed, RunInvalid, RunTimeout
from app.simulations import service
from app.simulations.http import NOT_FOUND, queue_run, run_or_404, succeeded_or_409
from app.simulations.result_schema import ResultModel
from app.simulations.schemas import (
    RunCreated,
    RunList,
    RunPatch,
    RunPublic,
    RunStatus,
    ValidationReport,
    run_public,
)
from engine.schema import ConsistModel

router = APIRouter(tags=["simulations"])


def _consist_body(limits: str) -> dict[str, Any]:
    """The consist as a request body; ``x-service-limits`` names the limits the route
    applies after the engine's validation ("queue": POST /simulations, "now": POST
    /simulate), which app.platform.openapi.openapi_schema states with this instance's numbers."""
    return {
        "requestBody": {
            "required": True,
            "description": "The consist JSON (docs/model.md §6); validated by the engine.",
            "content": {
                "application/json": {"schema": {"$ref": "#/components/schemas/ConsistModel"}}
            },
        },
        "x-service-limits": limits,
    }


# POST /validate answers 200 to any body, the empty one and non-JSON included (it reports
# valid: false): declaring the consist schema alone would tell a client, and a
# schema-driven tester, that it refuses what it accepts. It is declared as "a consist, or
# anything": a generated client types the body as the consist model (and sends one), and
# no body is out of the schema. One media type (application/json): a generator reads no
# "*/*". The example is still the paper's consist.
_ANY_BODY = {
    "requestBody": {
        "required": False,
        "description": "The consist JSON to check (docs/model.md §6, schema at GET "
        "/api/v1/schemas/consist). Any body is answered 200, an unreadable one with "
        "valid: false.",
        "content": {
            "application/json": {
                "schema": {"anyOf": [{"$ref": "#/components/schemas/ConsistModel"}, {}]}
            }
        },
    }
}
_REJECTED: Responses = {
    413: error("body larger than LTDSIM_MAX_BODY_BYTES"),
    422: invalid(
        "invalid consist (or query parameter), or beyond a service limit "
        "(LTDSIM_MAX_VEHICLES, ..._SIMULATED_S, ..._SERIES_VALUES): every problem by path"
    ),
}
_RETRY_AFTER = {"Retry-After": {"description": "seconds to wait", "schema": {"type": "integer"}}}
_NOT_SUCCEEDED: Responses = {409: error("the run has not succeeded (yet): its status and error")}


def _link(path: str, method: str, description: str) -> dict[str, Any]:
    """An OpenAPI link from a response carrying a run's ``id`` to the operation on that run
    (clients and schemathesis's stateful phase follow it)."""
    ref = path.replace("~", "~0").replace("/", "~1")
    return {
        "operationRef": f"#/paths/{ref}/{method}",
        "parameters": {"run_id": "$response.body#/id"},
        "description": description,
    }


_RUN = "/api/v1/simulations/{run_id}"
_RUN_LINKS = {
    "GetSimulation": _link(_RUN, "get", "the run's status and progress"),
    "GetResult": _link(f"{_RUN}/result", "get", "its result once it has succeeded"),
    "GetSeries": _link(f"{_RUN}/series", "get", "its series once it has succeeded"),
    "GetConsist": _link(f"{_RUN}/consist", "get", "the consist as posted"),
    "GetReport": _link(f"{_RUN}/report", "get", "its HTML report once it has succeeded"),
    "UpdateSimulation": _link(_RUN, "patch", "rename it, or change its notes or tags"),
    "DeleteSimulation": _link(_RUN, "delete", "cancel it, or delete it once finished"),
}


@router.post(
    "/simulations",
    status_code=status.HTTP_202_ACCEPTED,
    response_model=RunCreated,
    openapi_extra=_consist_body("queue"),
    responses={
        202: {
            "description": "queued (or, with cached: true, already succeeded)",
            "headers": {"Location": {"description": "the run's URL", "schema": {"type": "string"}}},
            "links": _RUN_LINKS,
        },
        **_REJECTED,
        **DATABASE_UNAVAILABLE,
        429: {
            **error(
                "too many queued or running runs of this client "
                "(LTDSIM_MAX_CONCURRENT_PER_CLIENT), or too many submissions of it in the "
                "last minute (LTDSIM_RATE_LIMIT_PER_MIN); nothing was stored"
            ),
            "headers": _RETRY_AFTER,
        },
        # Listed after DATABASE_UNAVAILABLE so that one entry names both causes of a 503.
        503: {
            **error(
                "the service cannot take the run now: LTDSIM_MAX_QUEUED runs are queued "
                "already (nothing was stored), or the database is unavailable"
            ),
            "headers": _RETRY_AFTER,
        },
    },
)
async def create_simulation(
    request: Request,
    response: Response,
    settings: SettingsDep,
    manager: ManagerDep,
    client: ClientDep,
    reuse: Annotated[
        bool, Query(description="reuse the stored result of an identical consist (cached: true)")
    ] = True,
) -> dict[str, Any]:
    """Queue a run of the posted consist; poll the URL in ``Location`` for its progress."""
    data = decode_json(await read_body(request, settings.max_body_bytes))
    return await queue_run(
        request, response, settings=settings, manager=manager, client=client, data=data, reuse=reuse
    )


@router.post(
    "/validate",
    response_model=ValidationReport,
    openapi_extra=_ANY_BODY,
    responses={413: _REJECTED[413]},
)
async def validate_consist(
    request: Request, settings: SettingsDep, _client: ClientDep
) -> dict[str, Any]:
    """Check a consist as ``POST /simulations`` would, without running or storing it.

    Answers 200 whether or not the consist is valid (the body is what is being checked;
    the dashboard calls it as the engineer types): ``valid``, the problems by path, and the
    warnings a run would carry.
    """
    body = await read_body(request, settings.max_body_bytes)
    return service.validation_report(body=body, settings=settings)


@router.get(
    "/simulations",
    response_model=RunList,
    responses={
        422: invalid("a query parameter out of its bounds, or a status not known"),
        **DATABASE_UNAVAILABLE,
    },
)
def list_simulations(
    session: SessionDep,
    _client: ClientDep,
    limit: Annotated[int, Query(ge=1, le=500, description="runs per page")] = 20,
    offset: Annotated[
        # le: what SQLite and PostgreSQL take as OFFSET (a 64-bit integer); a larger one
        # was a 500 from the database driver (found by schemathesis).
        int, Query(ge=0, le=2**63 - 1, description="runs to skip")
    ] = 0,
    q: Annotated[
        str | None,
        Query(max_length=200, description="text in the name, notes or tags, ignoring case"),
    ] = None,
    tag: Annotated[
        list[str],
        Query(
            max_length=TAGS_MAX,
            description="runs with this tag, ignoring case; repeated (at most "
            f"{TAGS_MAX} times) or comma-separated: with every one",
        ),
    ] = [],  # noqa: B006 - FastAPI copies a Query default, it is never shared
    run_status: Annotated[
        list[RunStatus],
        Query(
            alias="status",
            max_length=5,
            description="runs in this status; repeated: in any of them",
        ),
    ] = [],  # noqa: B006 - as tag
) -> dict[str, Any]:
    """Stored runs, newest first, that match ``q``, ``tag`` and ``status``, a page at a
    time, with the number that match in all (``total``)."""
    tags = [part for value in tag for part in value.split(",")]
    # the bound of the repeated parameter also holds for the comma-separated tags (a
    # thousand of them in one value made SQLite's query too deep: a false 503)
    if len(tags) > TAGS_MAX or any(len(t) > TAG_MAX for t in tags):
        raise HTTPException(
            status.HTTP_422_UNPROCESSABLE_CONTENT,
            [
                {
                    "loc": ["query", "tag"],
                    "path": "tag",
                    "msg": f"at most {TAGS_MAX} tags of at most {TAG_MAX} characters each",
                }
            ],
        )
    items, total = service.list_runs(
        session=session, limit=limit, offset=offset, q=q, tags=tags, statuses=list(run_status)
    )
    return {
        "items": [run_public(run) for run in items],
        "total": total,
        "limit": limit,
        "offset": offset,
    }


def _patch_body() -> dict[str, Any]:
    """RunPatch as the documented body: read raw (as the train library's bodies are), so
    FastAPI does not see it."""
    return {
        "requestBody": {
            "required": True,
            "description": "The fields to change; the others stay.",
            "content": {"application/json": {"schema": RunPatch.model_json_schema()}},
        }
    }


@router.patch(
    "/simulations/{run_id}",
    response_model=RunPublic,
    openapi_extra=_patch_body(),
    responses={
        200: {"description": "the run as changed", "links": _RUN_LINKS},
        **NOT_FOUND,
        413: _REJECTED[413],
        422: invalid("invalid body: every problem by path (name, notes, tags)"),
    },
)
async def update_simulation(
    run_id: str, request: Request, settings: SettingsDep, session: SessionDep, _client: ClientDep
) -> dict[str, Any]:
    """Rename a run, or change its notes or tags (its consist and result stay as they are)."""
    patch = service.read_patch(decode_json(await read_body(request, settings.max_body_bytes)))
    run = await run_in_threadpool(service.update_run, session=session, run_id=run_id, patch=patch)
    if run is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"no simulation {run_id!r}")
    return run_public(run)


@router.get(
    "/simulations/{run_id}",
    response_model=RunPublic,
    responses={200: {"links": _RUN_LINKS}, **NOT_FOUND},
)
def get_simulation(run_id: str, session: SessionDep, _client: ClientDep) -> dict[str, Any]:
    """A run's status, progress (0..1 while running), error and timestamps."""
    return run_public(run_or_404(session, run_id))


@router.delete(
    "/simulations/{run_id}",
    response_model=RunPublic,
    responses={
        200: {"description": "the queued or running run was cancelled"},
        204: {"description": "the finished run was deleted"},
        **NOT_FOUND,
    },
)
def delete_simulation(
    run_id: str, session: SessionDep, manager: ManagerDep, _client: ClientDep
) -> Any:
    """Cancel a queued or running run (200, status cancelled) or delete a finished one (204)."""
    run = run_or_404(session, run_id)
    if service.cancel_or_delete(session=session, manager=manager, run=run):
        return run_public(run_or_404(session, run_id))
    return Response(status_code=status.HTTP_204_NO_CONTENT)


@router.get(
    "/simulations/{run_id}/consist",
    responses={**NOT_FOUND, 200: {"model": ConsistModel}},
)
def get_simulation_consist(run_id: str, session: SessionDep, _client: ClientDep) -> dict[str, Any]:
    """The consist JSON as it was posted."""
    return run_or_404(session, run_id).consist


@router.get(
    "/simulations/{run_id}/result",
    responses={200: {"model": ResultModel}, **NOT_FOUND, **_NOT_SUCCEEDED},
)
def get_simulation_result(
    run_id: str,
    session: SessionDep,
    _client: ClientDep,
    series: Annotated[
        bool, Query(description="include the full series (docs/model.md §8)")
    ] = False,
) -> dict[str, Any]:
    """Summary and per-coupling maxima (docs/model.md §8), the JSON ``ltdsim simulate`` prints,
    and the worst compression and tension (``worst``)."""
    run = run_or_404(session, run_id)
    succeeded_or_409(run)
    return service.stored_result(run=run, series=series)


@router.post(
    "/simulate",
    openapi_extra=_consist_body("now"),
    responses={
        200: {"model": ResultModel},
        **_REJECTED,
        500: error("the solver failed, or its worker died"),
        504: error("the run took longer than LTDSIM_RUN_TIMEOUT_S"),
    },
)
async def simulate_now(
    request: Request,
    settings: SettingsDep,
    manager: ManagerDep,
    _client: ClientDep,
    series: Annotated[bool, Query(description="include the full series")] = False,
) -> dict[str, Any]:
    """Run a small consist now and answer with its result (nothing is stored).

    Bounded by LTDSIM_SYNC_MAX_VEHICLES and LTDSIM_SYNC_MAX_SIMULATED_S; larger trains go
    through POST /simulations. The run takes a worker of the pool ahead of queued runs.
    """
    data = decode_json(await read_body(request, settings.max_body_bytes))
    consist = service.consist_for_now(data=data, settings=settings)
    try:
        return await service.simulate_now(manager=manager, consist=consist, series=series)
    except RunInvalid as exc:
        # The engine refused the consist only as it built the train: still a 422, in the
        # shape every 422 has (the spec declares one model for them all).
        raise HTTPException(
            status.HTTP_422_UNPROCESSABLE_CONTENT,
            [{"loc": ["body"], "path": "", "msg": exc.reason}],
        ) from None
    except RunTimeout as exc:
        raise HTTPException(status.HTTP_504_GATEWAY_TIMEOUT, exc.reason) from None
    except RunFailed as exc:
        raise HTTPException(status.HTTP_500_INTERNAL_SERVER_ERROR, exc.reason) from None
