"""Runs, series, presets and health as the API shows them (``XPublic`` models)."""

from __future__ import annotations

from datetime import datetime
from typing import TYPE_CHECKING, Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from app.schemas.result import Summary, WorstForce, WorstForces
from engine.result import worst_couplings

if TYPE_CHECKING:
    from app.models import Run

RunStatus = Literal["queued", "running", "succeeded", "failed", "cancelled"]


def worst_forces(couplings: list[dict[str, Any]] | None) -> WorstForces | None:
    """The worst compression and tension among a result's couplings, by the engine's rule
    (`engine.result.worst_couplings`); None before the run has succeeded and for a train
    of one vehicle, which has no coupling."""
    if not couplings:
        return None
    forces = {
        kind: WorstForce(
            kn=coupling[f"max_{kind}_kn"],
            index=coupling["index"],
            time_s=coupling[f"max_{kind}_time_s"],
        )
        for kind, coupling in worst_couplings(couplings).items()
        if coupling is not None  # None: no coupling carried a force of that kind
    }
    return WorstForces(**forces)


class RunPublic(BaseModel):
    """A run's state; ``summary`` is present once it has succeeded."""

    model_config = ConfigDict(from_attributes=True)

    id: str
    name: str
    status: RunStatus
    progress: float = Field(ge=0, le=1, description="fraction of the simulated time done [-]")
    error: str | None = Field(None, description="why the run failed or was cancelled")
    created_at: datetime
    started_at: datetime | None = None
    finished_at: datetime | None = None
    cached: bool = Field(
        False, description="true: the result was reused from an identical earlier run (cached_from)"
    )
    cached_from: str | None = None
    summary: Summary | dict[str, Any] | None = None
    worst: WorstForces | None = Field(
        None, description="worst compression and tension of the run, once it has succeeded"
    )


def run_public(run: Run) -> dict[str, Any]:
    """A stored run as GET /simulations/{id} shows it, ``worst`` computed as it is served
    (so runs stored before it existed show it too)."""
    public = RunPublic.model_validate(run)
    public.worst = worst_forces(run.couplings)
    return public.model_dump(mode="json")


class RunCreated(RunPublic):
    """Answer to POST /simulations; the ``Location`` header points at the run."""

    url: str = Field(description="where to poll the run")


class RunList(BaseModel):
    items: list[RunPublic]
    total: int = Field(description="number of runs stored")
    limit: int
    offset: int


class SeriesPublic(BaseModel):
    """Time series of one run, possibly down-sampled; inner lists follow ``couplings``/``vehicles``."""

    model_config = ConfigDict(extra="allow")

    t_s: list[float] = Field(description="sample times [s]")
    stroke_mm: list[list[float]] | None = Field(None, description="per selected coupling [mm]")
    force_kn: list[list[float]] | None = Field(
        None, description="per selected coupling, tension > 0 [kN]"
    )
    speed_kmh: list[list[float]] | None = Field(None, description="per selected vehicle [km/h]")
    brake_force_kn: list[list[float]] | None = Field(None, description="per selected vehicle [kN]")
    cylinder_fraction: list[list[float]] | None = Field(
        None, description="per selected vehicle, p/p_max [-]"
    )
    couplings: list[int] = Field(description="coupling numbers of the rows (1-based)")
    vehicles: list[int] = Field(description="vehicle numbers of the rows (1-based)")
    samples: int = Field(description="samples in the stored series")
    downsampled: bool = Field(description="true: min/max per bucket were kept, every peak survives")


class PresetSummary(BaseModel):
    name: str = Field(description="preset name for GET /presets/{name}")
    title: str = Field(description="the consist's own name")
    vehicles: int


class ValidationIssue(BaseModel):
    loc: list[str | int] = Field(
        description='where, as FastAPI does: ["body", "vehicles", 3, "mass_t"]'
    )
    path: str = Field(description="where, as the engine names it: vehicles[3].mass_t")
    msg: str = Field(description="why it is rejected")


class ValidationProblem(BaseModel):
    detail: list[ValidationIssue]


class ValidationReport(BaseModel):
    valid: bool = Field(description="POST /simulations would accept this consist")
    detail: list[ValidationIssue] = Field(
        description="every problem, as a 422 of POST /simulations would list it"
    )
    warnings: list[str] = Field(
        description="what a run of it will warn of, known before running (empty if invalid)"
    )


class HealthPublic(BaseModel):
    model_config = ConfigDict(extra="allow")

    status: Literal["ok", "degraded"]
    version: str
    auth: Literal["api-keys", "open"]
    instance: str = Field(description="LTDSIM_INSTANCE_ID: the instance that answered")
    database: dict[str, Any]
    pool: dict[str, Any]
