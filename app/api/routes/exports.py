"""Downloads of a run's data: its time series as JSON or CSV."""

from __future__ import annotations

from enum import StrEnum
from typing import Annotated, Any

from fastapi import APIRouter, HTTPException, Query, status
from fastapi.responses import StreamingResponse

from app import series as series_view
from app import service
from app.api.deps import ClientDep, SessionDep
from app.api.routes.simulations import _NOT_FOUND, _run_or_404, _succeeded_or_409
from app.schemas import SeriesPublic
from app.schemas.errors import error, invalid

router = APIRouter(tags=["simulations"])


class SeriesFormat(StrEnum):
    """The media of a series download; an enum so a wrong value is answered with the
    allowed ones ("Input should be 'json' or 'csv'") and OpenAPI lists them."""

    json = "json"
    csv = "csv"


@router.get(
    "/simulations/{run_id}/series",
    response_model=SeriesPublic,
    response_model_exclude_none=True,
    responses={
        200: {
            "content": {"text/csv": {"schema": {"type": "string"}}},
            "description": "JSON, or CSV with format=csv",
        },
        **_NOT_FOUND,
        409: error("the run has not succeeded (yet), or has no stored series"),
        422: invalid("a query parameter is invalid, e.g. a coupling the train does not have"),
    },
)
def get_simulation_series(
    run_id: str,
    session: SessionDep,
    _client: ClientDep,
    quantities: Annotated[
        str | None,
        Query(
            description="comma-separated: stroke_mm, force_kn, speed_kmh, brake_force_kn, cylinder_fraction (default all)"
        ),
    ] = None,
    couplings: Annotated[
        str | None, Query(description="coupling numbers, e.g. 1,2,5-7 (default all)")
    ] = None,
    vehicles: Annotated[
        str | None, Query(description="vehicle numbers, e.g. 1,11 (default all)")
    ] = None,
    max_points: Annotated[
        int | None,
        Query(
            ge=0,
            le=1_000_000,
            description="down-sample to about this many samples keeping every "
            "min and max (JSON default 2000, CSV default all; 0: all)",
        ),
    ] = None,
    from_s: Annotated[
        float | None,
        Query(description="keep samples at or after this time [s] (default: the start)"),
    ] = None,
    to_s: Annotated[
        float | None,
        Query(
            description="keep samples at or before this time [s] (default: the end); "
            "must be greater than from_s. max_points applies within [from_s, to_s]; a window "
            "outside the run answers an empty selection"
        ),
    ] = None,
    format: Annotated[SeriesFormat, Query(description="json or csv")] = SeriesFormat.json,
) -> Any:
    """Time series of a succeeded run, selected and down-sampled without losing a peak."""
    run = _run_or_404(session, run_id)
    _succeeded_or_409(run)
    if max_points is None:
        max_points = 2000 if format is SeriesFormat.json else 0
    try:
        selection = service.series_selection(
            run=run,
            quantities=quantities,
            couplings=couplings,
            vehicles=vehicles,
            max_points=max_points,
            from_s=from_s,
            to_s=to_s,
        )
    except service.NoSeries as exc:
        raise HTTPException(status.HTTP_409_CONFLICT, str(exc)) from None
    except series_view.SelectionError as exc:
        raise HTTPException(
            status.HTTP_422_UNPROCESSABLE_CONTENT,
            [{"loc": ["query", exc.param], "path": exc.param, "msg": str(exc)}],
        ) from None
    if format is SeriesFormat.csv:
        return StreamingResponse(
            series_view.iter_csv(selection),
            media_type="text/csv",
            headers={"Content-Disposition": f'attachment; filename="ltdsim-{run.id}.csv"'},
        )
    return series_view.to_json(selection)
