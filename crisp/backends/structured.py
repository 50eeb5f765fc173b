"""Structured replies over any :class:`~crisp.backends.vlm.VLMClient`.

:func:`ask_json` sends a request, parses the reply as JSON (repairing
almost-JSON: fenced code blocks, prose around the object, trailing commas),
validates it against the request's schema and, if that fails, re-asks with the
error a bounded number of times before raising :class:`ModelOutputError`.
"""

from __future__ import annotations

import functools
import json
import re
from typing import Any

import attrs

from crisp.backends.vlm import Message, Reply, Request, VLMClient
from crisp.errors import CrispError, ModelOutputError
from crisp.secrets import scrub

_FENCE_TAG = re.compile(r"\A[ \t]*(?:json5?|JSON)?[ \t]*\r?\n?")
_OPENER = re.compile(r"[{\[]")
_MAX_CANDIDATES = 8
_MAX_OPENERS = 16  # bounds the work on long or deeply nested replies (each scan is linear)


def _balanced(text: str, start: int) -> str | None:
    """The bracketed span opening at ``text[start]``, string-aware; None if unclosed."""
    stack: list[str] = []
    in_str = False
    escape = False
    for i in range(start, len(text)):
        ch = text[i]
        if in_str:
            if escape:
                escape = False
            elif ch == "\\":
                escape = True
            elif ch == '"':
                in_str = False
        elif ch == '"':
            in_str = True
        elif ch in "{[":
            stack.append("}" if ch == "{" else "]")
        elif ch in "}]":
            if not stack or stack.pop() != ch:
                return None
            if not stack:
                return text[start : i + 1]
    return None


def _drop_trailing_commas(text: str) -> str:
    """Remove commas directly before a closing bracket, outside strings."""
    out: list[str] = []
    in_str = False
    escape = False
    for ch in text:
        if in_str:
            out.append(ch)
            if escape:
                escape = False
            elif ch == "\\":
                escape = True
            elif ch == '"':
                in_str = False
            continue
        if ch == '"':
            in_str = True
        elif ch in "}]":
            j = len(out) - 1
            while j >= 0 and out[j].isspace():
                j -= 1
            if j >= 0 and out[j] == ",":
                del out[j]
        out.append(ch)
    return "".join(out)


def _candidates(text: str) -> list[str]:
    stripped = text.strip().lstrip("\ufeff")
    cands = [stripped]
    if "```" in text:  # contents of fenced blocks: the odd pieces between fences
        for block in text.split("```")[1:_MAX_CANDIDATES * 2:2]:
            cands.append(_FENCE_TAG.sub("", block, count=1).strip())
    pos, tried = 0, 0
    while tried < _MAX_OPENERS and len(cands) < _MAX_CANDIDATES:
        opener = _OPENER.search(text, pos)
        if opener is None:
            break
        tried += 1
        span = _balanced(text, opener.start())
        if span is not None:
            cands.append(span)
            pos = opener.start() + len(span)  # openers inside the span are not tried
        else:
            pos = opener.start() + 1
    seen: set[str] = set()
    return [c for c in cands if c and not (c in seen or seen.add(c))]


def _loads(text: str) -> tuple[bool, Any]:
    try:
        return True, json.loads(text)
    except (ValueError, RecursionError):
        return False, None


def parse_json_reply(text: str, *, stage: str = "") -> Any:
    """The JSON value in a model reply, repairing almost-JSON.

    Accepts a bare JSON value, a fenced ```json block, an object or array with
    prose around it, and trailing commas.

    Raises:
        ModelOutputError: no JSON value can be recovered (``raw`` holds the text).

    >>> parse_json_reply('Sure! ```json\\n{"score": 7,}\\n```')
    {'score': 7}
    """
    if not isinstance(text, str):
        raise ModelOutputError(
            f"expected reply text, got {type(text).__name__}", stage=stage, raw=repr(text)
        )
    cands = _candidates(text)
    objects = [c for c in cands if c[:1] in "{["]
    # Prefer an object/array found anywhere over a bare scalar (e.g. "3 items: {...}").
    for cand in objects + [c for c in cands if c not in objects]:
        for attempt in (cand, _drop_trailing_commas(cand)):
            ok, value = _loads(attempt)
            if ok:
                return value
    preview = scrub(text[:200])
    raise ModelOutputError(
        f"stage '{stage}': the reply is not JSON and no JSON object could be recovered "
        f"from it (starts: {preview!r})",
        stage=stage,
        raw=scrub(text),
    )


@functools.lru_cache(maxsize=64)
def _validator(schema_json: str) -> Any:
    """A checked validator for a schema (cached: checking a schema costs milliseconds)."""
    import jsonschema

    schema = json.loads(schema_json)
    cls = jsonschema.validators.validator_for(schema)
    try:
        cls.check_schema(schema)
    except jsonschema.SchemaError as e:
        raise CrispError(f"the request's JSON schema is invalid: {e.message}") from None
    return cls(schema)


def validate(value: Any, schema: dict[str, Any] | None) -> list[str]:
    """Human-readable schema violations of ``value`` (empty when valid).

    Raises:
        CrispError: ``schema`` itself is not a valid JSON schema.
    """
    if schema is None:
        return []
    validator = _validator(json.dumps(schema, sort_keys=True))
    errors = []
    for err in sorted(validator.iter_errors(value), key=lambda e: list(e.path)):
        where = "$" + "".join(f"[{p!r}]" if isinstance(p, str) else f"[{p}]" for p in err.path)
        errors.append(f"at {where}: {err.message}")
        if len(errors) >= 10:
            break
    return errors


def schema_prompt(schema: dict[str, Any]) -> str:
    """Instruction text that puts a JSON schema in the prompt (for models without
    native ``response_format`` support)."""
    return (
        "Reply with a single JSON value and nothing else (no prose, no code fences). "
        "It must validate against this JSON Schema:\n" + json.dumps(schema, indent=1)
    )


def reask_prompt(problem: str) -> str:
    return (
        "Your previous reply could not be used: "
        + problem
        + "\nReply again with only the corrected JSON."
    )


def check_reply(reply: Reply, schema: dict[str, Any] | None, stage: str) -> tuple[Any, str]:
    """(parsed value, "") when ``reply`` is valid, else (None, the problem)."""
    try:
        value = parse_json_reply(reply.text, stage=stage)
    except ModelOutputError as e:
        return None, str(e)
    errors = validate(value, schema)
    if errors:
        return None, "the JSON does not match the schema: " + "; ".join(errors)
    return value, ""


def _next_request(req: Request, reply: Reply, problem: str) -> Request:
    return req.with_messages(Message.assistant(reply.text), Message.user(reask_prompt(problem)))


def _give_up(client: VLMClient, request: Request, reply: Reply, problem: str, n: int) -> None:
    raise ModelOutputError(
        f"stage '{request.stage}': model '{client.model}' gave no valid JSON after {n} "
        f"attempt(s); last problem: {scrub(problem)}. Raise max_reasks, simplify the "
        "schema, or use a stronger model.",
        stage=request.stage,
        raw=scrub(reply.text),
    )


def ask_json(client: VLMClient, request: Request, *, max_reasks: int = 2) -> Reply:
    """Ask ``client`` and return a reply whose ``parsed`` is validated JSON.

    Args:
        client: any VLMClient (wrap it in a RecordingClient to ledger every attempt).
        request: the request; its ``schema`` (if any) is what the reply must satisfy.
        max_reasks: how many times to re-ask, quoting the error, after a bad reply.

    Raises:
        ModelOutputError: still no valid reply after ``max_reasks`` re-asks.

    >>> from crisp.backends.scripted import ScriptedVLM
    >>> ask_json(ScriptedVLM(['{"ok": true}']), Request("demo", "ok?")).parsed
    {'ok': True}
    """
    if max_reasks < 0:
        raise CrispError(f"max_reasks must be >= 0, got {max_reasks}")
    req = request
    for i in range(max_reasks + 1):
        reply = client.complete(req)
        value, problem = check_reply(reply, request.schema, request.stage)
        if not problem:
            return attrs.evolve(reply, parsed=value)
        client.forget(req)
        if i < max_reasks:
            req = _next_request(req, reply, problem)
    _give_up(client, request, reply, problem, max_reasks + 1)
    raise AssertionError("unreachable")


async def aask_json(client: VLMClient, request: Request, *, max_reasks: int = 2) -> Reply:
    """Async :func:`ask_json` (uses ``client.acomplete``)."""
    if max_reasks < 0:
        raise CrispError(f"max_reasks must be >= 0, got {max_reasks}")
    req = request
    for i in range(max_reasks + 1):
        reply = await client.acomplete(req)
        value, problem = check_reply(reply, request.schema, request.stage)
        if not problem:
            return attrs.evolve(reply, parsed=value)
        client.forget(req)
        if i < max_reasks:
            req = _next_request(req, reply, problem)
    _give_up(client, request, reply, problem, max_reasks + 1)
    raise AssertionError("unreachable")
