"""RecordingClient: any VLMClient, with the run's budget checked and every exchange ledgered."""

from __future__ import annotations

import time

from crisp.backends.vlm import Reply, Request, VLMClient
from crisp.errors import CrispError
from crisp.ledger import Budget, Ledger


class RecordingClient(VLMClient):
    """Wraps any client: checks the budget before each call, ledgers each exchange.

    Args:
        inner: the client that answers.
        ledger: where exchanges are recorded (None: not recorded).
        budget: limits checked before each call (None: unlimited; needs a ledger).

    >>> import tempfile
    >>> from crisp.backends.scripted import ScriptedVLM
    >>> client = RecordingClient(ScriptedVLM(["a", "b"]), Ledger(tempfile.mkdtemp()),
    ...                          Budget(max_calls=1))
    >>> client.complete(Request("demo", "1")).text
    'a'
    >>> client.complete(Request("demo", "2"))  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    crisp.errors.BudgetExceeded: budget max_calls=1 reached (1 calls made) before a call ...
    """

    def __init__(self, inner: VLMClient, ledger: Ledger | None = None,
                 budget: Budget | None = None) -> None:
        if budget is not None and ledger is None:
            raise CrispError("a Budget needs a Ledger to count against; pass ledger=Ledger(dir)")
        self.inner = inner
        self.ledger = ledger
        self.budget = budget

    @property
    def model(self) -> str:
        return self.inner.model

    def forget(self, request: Request) -> None:
        self.inner.forget(request)

    @property
    def supports_images(self) -> bool:
        return self.inner.supports_images

    @property
    def supports_schema(self) -> bool:
        return self.inner.supports_schema

    def _reserve(self, request: Request) -> None:
        if self.ledger is not None:
            self.ledger.reserve(request, self.budget, model=self.model)

    def _release(self, request: Request) -> None:
        if self.ledger is not None:
            self.ledger.release(request)

    def _record(self, request: Request, reply: Reply | None, error: BaseException | None,
                t_start: float) -> None:
        if self.ledger is not None:
            self.ledger.record(request, reply, model=self.model, error=error, t_start=t_start,
                               latency_s=time.time() - t_start)

    def complete(self, request: Request) -> Reply:
        self._reserve(request)
        t_start = time.time()
        try:
            reply = self.inner.complete(request)
        except Exception as e:
            self._record(request, None, e, t_start)
            raise
        else:
            self._record(request, reply, None, t_start)
            return reply
        finally:
            self._release(request)

    async def acomplete(self, request: Request) -> Reply:
        self._reserve(request)
        t_start = time.time()
        try:
            reply = await self.inner.acomplete(request)
        except Exception as e:
            self._record(request, None, e, t_start)
            raise
        else:
            self._record(request, reply, None, t_start)
            return reply
        finally:
            self._release(request)
