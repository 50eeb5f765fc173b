"""A tiny OpenAI-compatible chat-completions server for tests and benchmarks.

It listens on 127.0.0.1 on a random port and answers ``POST .../chat/completions``.
Each test decides the behaviour: queue responses with :meth:`FakeOpenAI.push`
(consumed in order) or set :attr:`FakeOpenAI.default`; every request body and
its headers (names lower-cased) are kept in
:attr:`FakeOpenAI.requests` and :attr:`FakeOpenAI.headers`.

Use it from a test module in ``tests/`` with::

    from fake_openai import FakeResponse, fake_server_fixture  # noqa: F401

and ask for the ``fake_server`` fixture.
"""

from __future__ import annotations

import json
import threading
import time
from collections import deque
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any

import pytest


class FakeResponse:
    """One scripted answer of the fake server.

    Args:
        content: the assistant message text of a 200 reply.
        status: HTTP status code.
        delay: seconds to wait before answering.
        headers: extra response headers (e.g. ``{"Retry-After": "1"}``).
        body: raw response body; replaces the generated JSON when given.
        tokens: (prompt_tokens, completion_tokens) reported in ``usage``.
    """

    def __init__(
        self,
        content: str = "ok",
        *,
        status: int = 200,
        delay: float = 0.0,
        headers: dict[str, str] | None = None,
        body: bytes | str | None = None,
        tokens: tuple[int, int] = (11, 7),
    ) -> None:
        self.content = content
        self.status = status
        self.delay = delay
        self.headers = dict(headers or {})
        self.body = body.encode() if isinstance(body, str) else body
        self.tokens = tokens

    def render(self, model: str) -> bytes:
        if self.body is not None:
            return self.body
        if self.status != 200:
            return json.dumps(
                {"error": {"message": f"fake error {self.status}", "type": "fake", "code": None}}
            ).encode()
        p, c = self.tokens
        return json.dumps(
            {
                "id": "chatcmpl-fake",
                "object": "chat.completion",
                "created": int(time.time()),
                "model": model,
                "choices": [
                    {
                        "index": 0,
                        "message": {"role": "assistant", "content": self.content},
                        "finish_reason": "stop",
                    }
                ],
                "usage": {"prompt_tokens": p, "completion_tokens": c, "total_tokens": p + c},
            }
        ).encode()


class FakeOpenAI:
    """The server's state: scripted responses and the requests it saw."""

    def __init__(self) -> None:
        self.default = FakeResponse()
        self.queue: deque[FakeResponse] = deque()
        self.requests: list[dict[str, Any]] = []
        self.headers: list[dict[str, str]] = []
        self.in_flight = 0
        self.max_in_flight = 0
        self._lock = threading.Lock()
        self._server: ThreadingHTTPServer | None = None
        self._thread: threading.Thread | None = None

    @property
    def url(self) -> str:
        assert self._server is not None
        return f"http://127.0.0.1:{self._server.server_address[1]}/v1"

    @property
    def count(self) -> int:
        return len(self.requests)

    def push(self, *responses: FakeResponse | str) -> None:
        for r in responses:
            self.queue.append(r if isinstance(r, FakeResponse) else FakeResponse(r))

    def _next(self, body: dict[str, Any], headers: dict[str, str]) -> FakeResponse:
        with self._lock:
            self.requests.append(body)
            self.headers.append(headers)
            return self.queue.popleft() if self.queue else self.default

    def start(self) -> FakeOpenAI:
        state = self

        class Handler(BaseHTTPRequestHandler):
            protocol_version = "HTTP/1.1"
            disable_nagle_algorithm = True  # no 40 ms delayed-ACK stalls on loopback

            def log_message(self, *args: Any) -> None:  # keep test output quiet
                pass

            def do_POST(self) -> None:  # noqa: N802
                n = int(self.headers.get("Content-Length") or 0)
                raw = self.rfile.read(n)
                try:
                    body = json.loads(raw)
                except ValueError:
                    body = {"_raw": raw.decode("utf-8", "replace")}
                resp = state._next(body, {k.lower(): v for k, v in self.headers.items()})
                with state._lock:
                    state.in_flight += 1
                    state.max_in_flight = max(state.max_in_flight, state.in_flight)
                try:
                    if resp.delay:
                        time.sleep(resp.delay)
                finally:
                    with state._lock:
                        state.in_flight -= 1
                payload = resp.render(str(body.get("model", "fake")))
                try:
                    self.send_response(resp.status)
                    self.send_header("Content-Type", "application/json")
                    self.send_header("Content-Length", str(len(payload)))
                    for k, v in resp.headers.items():
                        self.send_header(k, v)
                    self.end_headers()
                    self.wfile.write(payload)
                except (BrokenPipeError, ConnectionResetError):  # client timed out
                    pass

        server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        server.daemon_threads = True
        server.block_on_close = False
        self._server = server
        self._thread = threading.Thread(target=server.serve_forever, args=(0.05,), daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        if self._server is not None:
            self._server.shutdown()
            self._server.server_close()
            self._server = None


@pytest.fixture(name="fake_server")
def fake_server_fixture():
    """A running :class:`FakeOpenAI`; stopped after the test."""
    server = FakeOpenAI().start()
    try:
        yield server
    finally:
        server.stop()
