"""What every model-backed stage shares: prompt templates and validated, re-asked replies."""

from __future__ import annotations

import functools
import string
from collections.abc import Callable
from importlib import resources
from typing import Any, TypeVar

import attrs

from crisp.backends.structured import ask_json, reask_prompt
from crisp.backends.vlm import Message, Reply, Request, VLMClient
from crisp.errors import CrispError, ModelOutputError
from crisp.secrets import scrub

T = TypeVar("T")


@functools.cache
def template(name: str) -> string.Template:
    """The prompt template ``crisp/prompts/<name>.txt`` (``$field`` placeholders)."""
    text = resources.files("crisp.prompts").joinpath(f"{name}.txt").read_text("utf-8")
    return string.Template(text)


def prompt(name: str, **fields: Any) -> str:
    """A filled prompt; a missing field is a programming error and says which."""
    try:
        return template(name).substitute({k: str(v) for k, v in fields.items()})
    except KeyError as err:
        raise CrispError(f"prompt {name!r} needs field {err.args[0]!r}") from None


def ask_record(
    client: VLMClient,
    request: Request,
    build: Callable[[Any], T],
    *,
    max_reasks: int = 2,
) -> tuple[T, Reply]:
    """Ask for JSON and turn it into a record with ``build``; re-ask on either failure.

    Schema problems are re-asked inside :func:`ask_json`; ``build`` raising a CrispError or
    ValueError (unknown joint, bad timing, empty step...) is re-asked here with that
    message, at most ``max_reasks`` times in all, then a ModelOutputError naming the stage.
    """
    req = request
    for attempt in range(max_reasks + 1):
        reply = ask_json(client, req, max_reasks=max_reasks - attempt)
        try:
            return build(reply.parsed), reply
        except (CrispError, ValueError, TypeError) as err:
            client.forget(req)  # a cached copy of this rejected reply must not come back
            problem = " ".join(str(err).split())
            if attempt == max_reasks:
                raise ModelOutputError(
                    f"stage '{request.stage}': model '{client.model}' replied with an unusable"
                    f" record after {attempt + 1} attempt(s): {scrub(problem)}",
                    stage=request.stage, raw=scrub(reply.text),
                ) from None
            req = req.with_messages(Message.assistant(reply.text),
                                    Message.user(reask_prompt(problem)))
    raise AssertionError("unreachable")


def with_client(stage: Any, client: VLMClient) -> Any:
    """A copy of an attrs stage using ``client`` (how the pipeline adds its ledger)."""
    if attrs.has(type(stage)) and "client" in attrs.fields_dict(type(stage)):
        return attrs.evolve(stage, client=client)
    return stage
