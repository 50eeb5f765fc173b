"""JSON Schemas of the model replies that become records, generated from those records
(the planner's timed steps, the codegen's step motions)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import attrs

from crisp.errors import ProgramError
from crisp.motion import Oscillation, StepMotion
from crisp.plan import Step


def step_motion_schema(
    joint_names: list[str] | tuple[str, ...],
    limits: Mapping[str, tuple[float, float]] | None = None,
) -> dict[str, Any]:
    """JSON Schema (draft 2020-12 subset) of one step's reply, built from the records.

    ``limits`` optionally adds ``minimum``/``maximum`` per target joint. "Exactly one
    of cycles or frequency_hz" is not expressed in the schema (providers reject
    ``oneOf``); :class:`Oscillation` enforces it when the reply is parsed.
    """
    names = list(joint_names)
    if not names:
        raise ProgramError("step_motion_schema needs at least one joint name")
    sm, osc = attrs.fields_dict(StepMotion), attrs.fields_dict(Oscillation)

    def doc(field: attrs.Attribute) -> str:
        return field.metadata.get("doc", field.name)

    target_props = {}
    for n in names:
        prop: dict[str, Any] = {"type": "number"}
        if limits and n in limits:
            prop["minimum"], prop["maximum"] = (float(x) for x in limits[n])
        target_props[n] = prop
    positive = {"type": "number", "exclusiveMinimum": 0}
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "StepMotion",
        "type": "object",
        "properties": {
            "step": {"type": "integer", "minimum": 1, "description": doc(sm["step"])},
            "description": {"type": "string", "description": doc(sm["description"])},
            "targets": {
                "type": "object", "description": doc(sm["targets"]),
                "properties": target_props, "propertyNames": {"enum": names},
                "additionalProperties": False,
            },
            "oscillations": {
                "type": "array", "description": doc(sm["oscillations"]),
                "items": {
                    "type": "object",
                    "description": "give exactly one of cycles or frequency_hz",
                    "properties": {
                        "joint": {"type": "string", "enum": names,
                                  "description": doc(osc["joint"])},
                        "amplitude": {**positive, "description": doc(osc["amplitude"])},
                        "cycles": {**positive, "description": doc(osc["cycles"])},
                        "frequency_hz": {**positive, "description": doc(osc["frequency_hz"])},
                    },
                    "required": ["joint", "amplitude"],
                    "additionalProperties": False,
                },
            },
        },
        "required": ["step", "targets", "oscillations"],
        "additionalProperties": False,
    }


def plan_steps_schema() -> dict[str, Any]:
    """JSON Schema of the planner's reply ``{"steps": [...]}``, built from :class:`Step`."""
    types = {"index": {"type": "integer", "minimum": 1}, "description": {"type": "string",
             "minLength": 1}, "start": {"type": "number", "minimum": 0},
             "end": {"type": "number", "exclusiveMinimum": 0}}
    props = {}
    for field in attrs.fields(Step):
        key = field.metadata.get("json", field.name)
        props[key] = {**types[field.name], "description": field.metadata.get("doc", field.name)}
    return {
        "type": "object",
        "properties": {"steps": {"type": "array", "minItems": 1, "items": {
            "type": "object", "properties": props, "required": list(props)}}},
        "required": ["steps"],
    }
