"""Studies as the API shows them (POST/GET /api/v1/studies ...); the study JSON itself is
the engine's model (engine.studies), as the consist is."""

from __future__ import annotations

from datetime import datetime
from typing import TYPE_CHECKING, Any, Literal

from pydantic import BaseModel, Field

if TYPE_CHECKING:
    from app.models import Study, StudyRun

StudyStatus = Literal["queued", "running", "done", "failed", "cancelled"]
Verdict = Literal["pass", "fail", "inconclusive"]


class StudyLinks(BaseModel):
    self: str = Field(description="the study: GET for its status, progress and summary")
    runs: str = Field(description="its per-run table (json, csv or parquet)")


class StudyCreated(BaseModel):
    """A study stored and queued (POST /studies)."""

    id: str
    status: StudyStatus
    size: int = Field(ge=1, description="runs of the study (1 for a calibration)")
    links: StudyLinks


class StudyItem(BaseModel):
    """A study as the list shows it: its state, without spec and results."""

    id: str
    name: str
    kind: Literal["sample", "calibration"]
    status: StudyStatus
    size: int = Field(ge=1, description="runs of the study (1 for a calibration)")
    done: int = Field(ge=0, description="runs computed and stored")
    failed: int = Field(ge=0, description="runs that failed (their error is in the run table)")
    progress: float = Field(ge=0, le=1, description="(done + failed) / size [-]")
    verdict: Verdict | None = Field(
        None, description="against the limits, from the summary (partial while running)"
    )
    created_at: datetime
    updated_at: datetime
    finished_at: datetime | None = None
    error: str | None = Field(None, description="why the study failed or was cancelled")


class StudyPublic(StudyItem):
    """A study: its state, its normalised spec, and its summary (partial while it runs) or
    its calibration."""

    spec: dict[str, Any] = Field(
        description="the study as the engine normalised it (seed fixed): POST it again for "
        "the same runs"
    )
    summary: dict[str, Any] | None = Field(
        None,
        description="engine.studies.summarise of the runs stored so far: percentiles with "
        "confidence intervals, exceedance probabilities and verdicts per output, the force "
        "envelope, sensitivity indices, the response surface (docs/studies.md)",
    )
    calibration: dict[str, Any] | None = Field(
        None,
        description="a calibration's fit (engine.studies.calibrate): parameters with value "
        "and standard error, residuals, rms, evaluations, success, message",
    )


class StudyList(BaseModel):
    items: list[StudyItem]
    total: int = Field(ge=0, description="studies in all")
    limit: int
    offset: int


class StudyRunItem(BaseModel):
    """One run of a study: its varied parameters and its maxima, or why it failed."""

    index: int = Field(ge=0, description="the run's number in the design, from 0")
    parameters: dict[str, float | int | str | bool | None] = Field(
        description="the varied values by column name"
    )
    row: dict[str, Any] | None = Field(
        None,
        description="its outputs (engine.studies.run_row): max_compression_kn, "
        "max_compression_coupling, max_tension_kn, ..., stopping_distance_m, and the "
        "per-coupling compression_kn and tension_kn",
    )
    error: str | None = Field(None, description="why the run failed")


class StudyRunList(BaseModel):
    items: list[StudyRunItem]
    total: int = Field(ge=0, description="runs stored so far")
    limit: int | None
    offset: int


def progress_of(study: Study) -> float:
    return min(1.0, (study.done + study.failed) / study.size) if study.size else 0.0


def study_item(study: Study) -> dict[str, Any]:
    return {
        "id": study.id,
        "name": study.name,
        "kind": study.kind,
        "status": study.status,
        "size": study.size,
        "done": study.done,
        "failed": study.failed,
        "progress": progress_of(study),
        "verdict": study.verdict,
        "created_at": study.created_at,
        "updated_at": study.updated_at,
        "finished_at": study.finished_at,
        "error": study.error,
    }


def study_public(study: Study) -> dict[str, Any]:
    return {
        **study_item(study),
        "spec": study.spec,
        "summary": study.summary,
        "calibration": study.calibration,
    }


def run_item(run: StudyRun) -> dict[str, Any]:
    return {
        "index": run.idx,
        "parameters": run.parameters or {},
        "row": run.row if run.error is None else None,
        "error": run.error,
    }
