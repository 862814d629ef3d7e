"""Reading the service's own JSON bodies (the train library's, a run's PATCH): a pydantic
model's problems as a ConsistRejected by path from the body's root, in the words the engine
uses for a consist's, so that every 422 has one shape."""

from __future__ import annotations

import typing
from typing import Any, TypeVar

from pydantic import BaseModel, ValidationError

from app.platform.consist_input import ConsistRejected, issue

M = TypeVar("M", bound=BaseModel)


def validated_body(model: type[M], data: Any) -> M:
    """``data`` as ``model``; its problems as a ConsistRejected, so that they answer the
    422 every body problem answers."""
    if not isinstance(data, dict):
        raise ConsistRejected([issue((), "must be a JSON object")])
    try:
        return model.model_validate(data)
    except ValidationError as err:
        raise ConsistRejected(
            [issue(tuple(e["loc"]), message(e, model)) for e in err.errors()]
        ) from None


def model_at(model: type[BaseModel], loc: tuple[Any, ...]) -> type[BaseModel]:
    """The model whose field `loc` (a pydantic error's location, the field last) names: the
    body's own, or one nested in it (a field of a model, or an item of a list of models)."""
    for part in loc[:-1]:
        if isinstance(part, int):
            continue
        field = model.model_fields.get(str(part))
        if field is None:
            break
        candidates = [field.annotation, *typing.get_args(field.annotation)]
        nested = [c for c in candidates if isinstance(c, type) and issubclass(c, BaseModel)]
        if not nested:
            break
        model = nested[0]
    return model


def message(error: Any, model: type[BaseModel]) -> str:
    """A problem of the library's own fields in the words the engine uses for a consist's."""
    kind, ctx, value = error["type"], error.get("ctx") or {}, error.get("input")
    if kind == "missing":
        return "field required"
    if kind == "extra_forbidden":
        fields = model_at(model, tuple(error["loc"])).model_fields
        return f"unknown field (allowed: {', '.join(fields)})"
    if kind in ("model_type", "model_attributes_type", "dict_type"):
        return f"must be an object, got {json_type(value)}"
    if kind == "string_type":
        return f"must be a string, got {json_type(value)}"
    if kind == "string_unicode":
        return "must be Unicode text (it holds a lone surrogate, \\ud800-\\udfff)"
    if kind == "string_too_short":
        return "must not be empty"
    if kind == "string_too_long":
        return f"must be at most {ctx['max_length']} characters, got {len(value)}"
    if kind == "list_type":
        items = "an array of strings" if tuple(error["loc"][-1:]) == ("tags",) else "an array"
        return f"must be {items}, got {json_type(value)}"
    if kind == "too_long":
        noun = "tags" if tuple(error["loc"][-1:]) == ("tags",) else "items"
        return f"at most {ctx['max_length']} {noun}, got {ctx.get('actual_length', len(value))}"
    if kind == "too_short":
        return f"at least {ctx['min_length']} item(s), got {ctx.get('actual_length', len(value))}"
    if kind == "value_error":
        return str(ctx.get("error", error["msg"]))
    if kind == "greater_than":
        return f"must be > {ctx['gt']}, got {value}"
    if kind == "less_than_equal":
        return f"must be <= {ctx['le']}, got {value}"
    if kind in ("float_type", "float_parsing", "finite_number"):
        return (
            f"must be a finite number, got {json_type(value) if kind != 'finite_number' else value}"
        )
    if kind in ("int_type", "int_from_float"):
        return f"must be an integer, got {json_type(value)}"
    if kind == "greater_than_equal":
        return f"must be >= {ctx['ge']}, got {value}"
    if kind == "literal_error":
        return f"must be one of {ctx['expected']}; got {value!r}"
    return error["msg"]


def json_type(value: Any) -> str:
    if value is None:
        return "null"
    return {dict: "object", list: "array", str: "string", bool: "boolean"}.get(
        type(value), "number" if isinstance(value, int | float) else type(value).__name__
    )
