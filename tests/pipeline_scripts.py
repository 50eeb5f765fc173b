"""Scripted replies shared by the pipeline, stage and CLI tests.

Everything here answers the pipeline's *real* requests: :func:`crisp.demo.demo_reply`
reads the stage, robot and step number from each request. :class:`Script` wraps it to
inject bad replies at chosen calls of a stage, and :func:`serve_demo` makes the fake
OpenAI-compatible HTTP server answer the same way from the wire bodies.
"""

from __future__ import annotations

import base64
import hashlib
import itertools
import json
from collections import defaultdict
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from crisp import PipelineConfig, ScriptedVLM
from crisp.backends.vlm import Message, Request
from crisp.demo import SCENARIO, demo_reply

#: Small images, one render process: pixel detail never matters in these tests.
CONFIG = PipelineConfig(size=(160, 120), workers=1)

_names = itertools.count()


def fresh_model() -> str:
    """A model name never used before in this session, so the analyzer's cached
    morphology summary (keyed on the model) is not reused and the call is really made."""
    return f"scripted-test-{next(_names)}"


class Script:
    """``demo_reply`` with bad replies injected.

    Args:
        bad: ``{stage: {call number of that stage (from 1): reply}}``; a reply is a str,
            a JSON-able value, or a function ``Request -> reply``. ``"always"`` as the call
            number answers every call of that stage with the bad reply.
    """

    def __init__(self, bad: Mapping[str, Mapping[int | str, Any]] | None = None) -> None:
        self.bad = {k: dict(v) for k, v in (bad or {}).items()}
        self.calls: dict[str, int] = defaultdict(int)

    def __call__(self, request: Request) -> str:
        self.calls[request.stage] += 1
        table = self.bad.get(request.stage, {})
        n = self.calls[request.stage]
        item = table.get(n, table.get("always"))
        if item is None:
            return demo_reply(request)
        if callable(item):
            item = item(request)
        return item if isinstance(item, str) else json.dumps(item)


def scripted(bad: Mapping[str, Mapping[int | str, Any]] | None = None, *,
             model: str | None = None) -> ScriptedVLM:
    return ScriptedVLM(Script(bad), model=model or fresh_model())


def good_reply(request: Request) -> dict[str, Any]:
    """The demo's reply to ``request`` as a dict (to corrupt one field of it)."""
    return json.loads(demo_reply(request))


def with_fields(**changes: Any) -> Callable[[Request], dict[str, Any]]:
    """A bad reply: the good one with ``changes`` applied."""
    def reply(request: Request) -> dict[str, Any]:
        return {**good_reply(request), **changes}
    return reply


def user_text(request: Request) -> str:
    return "\n".join(m.text for m in request.messages if m.role == "user")


def first_text(request: Request) -> str:
    """The first user message: the stage's prompt, without any re-ask."""
    return next(m.text for m in request.messages if m.role == "user")


def requests_of(history, stage: str) -> list[Request]:
    return [r for r in history if r.stage == stage]


def sha256_file(path: str | Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def ledger_lines(run_dir: Path) -> list[dict[str, Any]]:
    return [json.loads(line) for line in (run_dir / "ledger.jsonl").read_text().splitlines()
            if line.strip()]


def run_json(run_dir: Path) -> dict[str, Any]:
    return json.loads((run_dir / "run.json").read_text())


# -- the fake HTTP server answering like the demo ------------------------------------------

#: A phrase of each stage's prompt (crisp/prompts/*.txt) -> the stage name.
PROMPT_STAGES = (
    ("Deterministic summary:", "analyzer.morphology"),
    ("what a socially aware person would do", "plan.translate"),
    ("Break the robot action", "plan.steps"),
    ("identify the candidate joints", "codegen.candidates"),
    ("Attached is the visual dictionary", "codegen.motion"),
)


def wire_text(body: dict[str, Any]) -> str:
    """The user text of an OpenAI chat-completions body."""
    parts = []
    for m in body.get("messages", []):
        if m.get("role") != "user":
            continue
        content = m.get("content")
        if isinstance(content, str):
            parts.append(content)
        else:
            parts += [c.get("text", "") for c in content if c.get("type") == "text"]
    return "\n".join(parts)


def wire_images(body: dict[str, Any]) -> list[str]:
    """sha256 of every image (PNG data URI) in an OpenAI chat-completions body."""
    out = []
    for m in body.get("messages", []):
        content = m.get("content")
        if isinstance(content, list):
            for c in content:
                if c.get("type") == "image_url":
                    _, b64 = c["image_url"]["url"].split(",", 1)
                    out.append(hashlib.sha256(base64.b64decode(b64)).hexdigest())
    return out


def wire_stage(body: dict[str, Any]) -> str:
    text = wire_text(body)
    return next((stage for phrase, stage in PROMPT_STAGES if phrase in text), "unknown")


def serve_demo(server) -> None:
    """Make a :class:`fake_openai.FakeOpenAI` answer every request like the demo model."""
    from fake_openai import FakeResponse

    queue_next = server._next

    def answer(body: dict[str, Any], headers: dict[str, str]):
        queued = queue_next(body, headers)  # records the request; queued replies win
        if queued is not server.default:
            return queued
        request = Request(wire_stage(body), [Message.user(wire_text(body))])
        return FakeResponse(demo_reply(request))

    server._next = answer


__all__ = ["CONFIG", "SCENARIO", "Script", "scripted", "serve_demo"]
