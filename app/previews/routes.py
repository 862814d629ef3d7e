"""Previews: what the editor shows of a consist before it runs (POST /previews/trip,
POST /previews/brake-effort)."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Request
from starlette.concurrency import run_in_threadpool

from app.platform.bodies import validated_body
from app.platform.consist_input import decode_json, read_body
from app.platform.deps import ClientDep, SettingsDep
from app.platform.errors import Responses, error, invalid
from app.previews import service
from app.previews.service import BrakeEffortRequest, BrakeEfforts, TripPreview

router = APIRouter(prefix="/previews", tags=["previews"])

_TOO_LARGE: Responses = {413: error("body larger than LTDSIM_MAX_BODY_BYTES")}

_CONSIST_BODY = {
    "requestBody": {
        "required": True,
        "description": "The consist JSON (docs/model.md §6); validated by the engine.",
        "content": {"application/json": {"schema": {"$ref": "#/components/schemas/ConsistModel"}}},
    },
    "x-service-limits": "queue",
}


@router.post(
    "/trip",
    response_model=TripPreview,
    openapi_extra=_CONSIST_BODY,
    responses={
        **_TOO_LARGE,
        422: invalid("invalid consist, or beyond a service limit: every problem by path"),
    },
)
async def preview_trip(
    request: Request, settings: SettingsDep, _client: ClientDep
) -> dict[str, Any]:
    """The trip card's effort curves per notch (engine.kernels.traction's laws), the driver's
    schedule as the engine unrolls it, and the facts the run page shows of the consist
    (has_air_brake, the schedule in words). Nothing is run nor stored."""
    data = decode_json(await read_body(request, settings.max_body_bytes))
    consist = service.validated(data, settings)
    return await run_in_threadpool(service.trip_preview, data=data, consist=consist)


@router.post(
    "/brake-effort",
    response_model=BrakeEfforts,
    openapi_extra={
        "requestBody": {
            "required": True,
            "description": "Vehicles' masses, each with its brake force in one form.",
            "content": {
                "application/json": {"schema": {"$ref": "#/components/schemas/BrakeEffortRequest"}}
            },
        }
    },
    responses={**_TOO_LARGE, 422: invalid("invalid body: every problem by path")},
)
async def preview_brake_effort(
    request: Request, settings: SettingsDep, _client: ClientDep
) -> dict[str, Any]:
    """Each vehicle's full brake force B_max = μ·m·g (paper eq. 4, the engine's g) as μ, in
    kN and in % of its weight, from whichever of the three is given: the editor's
    conversions, so that the page holds no brake formula. Nothing is run nor stored."""
    body = validated_body(
        BrakeEffortRequest, decode_json(await read_body(request, settings.max_body_bytes))
    )
    return service.brake_efforts(body)
