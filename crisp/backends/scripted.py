"""A scripted model: canned replies and injected faults, for tests and demos.

:class:`ScriptedVLM` is a real :class:`~crisp.backends.vlm.VLMClient`; wrap it in
a :class:`~crisp.ledger.RecordingClient` and it goes through exactly the same
recording, parsing, validation and re-ask path as a provider model.
"""

from __future__ import annotations

import json
import random
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from crisp.backends.vlm import Reply, Request, VLMClient
from crisp.errors import CrispError, TransientModelError, UnknownNameError, close_matches

FAULT_KINDS = ("timeout", "rate_limit", "server_error", "malformed")
MALFORMED_TEXT = '{"this reply is": "cut off'

ReplyLike = str | dict | list | Reply | BaseException
Script = Sequence[Any] | Mapping[str, Any] | Callable[[Request], Any]


class ScriptedVLM(VLMClient):
    """Replies from a script instead of a model.

    Args:
        script: one of
            - a list: the replies in call order;
            - a mapping ``stage -> reply or list of replies`` (a list is consumed
              in order, a single value answers every call of that stage);
            - a function ``Request -> reply``.
            A reply is a str, a dict/list (sent as JSON), a :class:`Reply`, or an
            exception instance (raised).
        model: the name recorded in the ledger.
        faults: ``{call index (from 0): kind}`` with kind one of "timeout",
            "rate_limit", "server_error" (raise TransientModelError) or
            "malformed" (reply with cut-off JSON); the scripted reply is not
            consumed by a faulted call.
        fault_rate: probability of a fault on any other call.
        fault_kinds: kinds drawn for ``fault_rate`` faults.
        seed: seed of the fault draw (runs are reproducible).
        supports_images: what :attr:`supports_images` reports.
        supports_schema: what :attr:`supports_schema` reports.

    Attributes:
        history: every request received, in order (faulted calls included).

    >>> vlm = ScriptedVLM({"critic": '{"score": 8}'}, faults={0: "malformed"})
    >>> vlm.complete(Request("critic", "rate it")).text
    '{"this reply is": "cut off'
    >>> vlm.complete(Request("critic", "rate it")).text
    '{"score": 8}'
    >>> len(vlm.history)
    2
    """

    def __init__(
        self,
        script: Script,
        *,
        model: str = "scripted",
        faults: Mapping[int, str | BaseException] | None = None,
        fault_rate: float = 0.0,
        fault_kinds: Sequence[str] = ("timeout", "rate_limit", "malformed"),
        seed: int = 0,
        supports_images: bool = True,
        supports_schema: bool = False,
    ) -> None:
        if isinstance(script, str | bytes):
            raise CrispError("ScriptedVLM script is a single string; wrap it in a list: [reply]")
        for kind in list((faults or {}).values()) + list(fault_kinds):
            if isinstance(kind, str) and kind not in FAULT_KINDS:
                hint = close_matches(kind, FAULT_KINDS)
                raise UnknownNameError(
                    f"unknown fault kind {kind!r}; known: {', '.join(FAULT_KINDS)}"
                    + (f" (did you mean {hint[0]!r}?)" if hint else "")
                )
        if not 0.0 <= fault_rate <= 1.0:
            raise CrispError(f"fault_rate must be within [0, 1], got {fault_rate}")
        self._script = script
        self._model = model
        self._faults = dict(faults or {})
        self._fault_rate = fault_rate
        self._fault_kinds = tuple(fault_kinds)
        self._rng = random.Random(seed)
        self._supports_images = supports_images
        self._supports_schema = supports_schema
        self._position = 0
        self._stage_positions: dict[str, int] = {}
        self._lock = threading.Lock()
        self.history: list[Request] = []

    @property
    def model(self) -> str:
        return self._model

    @property
    def supports_images(self) -> bool:
        return self._supports_images

    @property
    def supports_schema(self) -> bool:
        return self._supports_schema

    def complete(self, request: Request) -> Reply:
        start = time.perf_counter()
        with self._lock:
            index = len(self.history)
            self.history.append(request)
            fault = self._faults.get(index)
            if fault is None and self._fault_rate and self._rng.random() < self._fault_rate:
                fault = self._rng.choice(self._fault_kinds)
            item = None if fault is not None else self._next(request)
        if fault is not None:
            item = self._fault(fault, index)
        if callable(item) and not isinstance(item, Reply):
            item = item(request)
        return self._as_reply(item, request, time.perf_counter() - start)

    def _next(self, request: Request) -> Any:
        script = self._script
        if callable(script) and not isinstance(script, Mapping):
            return script
        if isinstance(script, Mapping):
            if request.stage not in script:
                hint = close_matches(request.stage, [str(k) for k in script])
                raise UnknownNameError(
                    f"ScriptedVLM has no reply for stage {request.stage!r}; scripted stages: "
                    f"{', '.join(map(str, script)) or 'none'}"
                    + (f" (did you mean {hint[0]!r}?)" if hint else "")
                )
            entry = script[request.stage]
            if not isinstance(entry, list | tuple):
                return entry
            pos = self._stage_positions.get(request.stage, 0)
            if pos >= len(entry):
                raise CrispError(
                    f"ScriptedVLM ran out of replies for stage {request.stage!r} after "
                    f"{len(entry)}; add more replies to its list"
                )
            self._stage_positions[request.stage] = pos + 1
            return entry[pos]
        if self._position >= len(script):
            raise CrispError(
                f"ScriptedVLM ran out of replies after {len(script)} call(s) "
                f"(call {self._position + 1} is from stage {request.stage!r}); add more replies"
            )
        self._position += 1
        return script[self._position - 1]

    def _fault(self, fault: str | BaseException, index: int) -> Any:
        if isinstance(fault, BaseException):
            raise fault
        if fault == "malformed":
            return MALFORMED_TEXT
        messages = {
            "timeout": "scripted timeout",
            "rate_limit": "scripted rate limit (429)",
            "server_error": "scripted server error (500)",
        }
        raise TransientModelError(
            f"{messages[fault]} at call {index} of model '{self._model}'",
            kind=fault,
            retry_after=0.0 if fault == "rate_limit" else None,
        )

    def _as_reply(self, item: Any, request: Request, latency: float) -> Reply:
        if isinstance(item, BaseException):
            raise item
        if isinstance(item, Reply):
            return item
        if isinstance(item, dict | list):
            text = json.dumps(item)
        elif isinstance(item, str):
            text = item
        else:
            raise CrispError(
                f"ScriptedVLM reply for stage {request.stage!r} is a {type(item).__name__}; "
                "use a str, dict, list, Reply, exception or function"
            )
        return Reply(
            text,
            model=self._model,
            images=len(request.images),
            cost=0.0,
            latency_s=latency,
            attempts=1,
        )
