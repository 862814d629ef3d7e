"""Pydantic models of the API's JSON: the consist (MODEL.md §6), the result (§8), runs."""

from app.schemas.result import ResultModel
from app.schemas.runs import (
    HealthPublic,
    PresetSummary,
    RunCreated,
    RunList,
    RunPublic,
    SeriesPublic,
    ValidationIssue,
    ValidationProblem,
)
from engine.schema import ConsistModel

__all__ = [
    "ConsistModel",
    "HealthPublic",
    "PresetSummary",
    "ResultModel",
    "RunCreated",
    "RunList",
    "RunPublic",
    "SeriesPublic",
    "ValidationIssue",
    "ValidationProblem",
]
