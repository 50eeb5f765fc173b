"""The ledger of model exchanges, run budgets, and the client wrapper that keeps both.

Every exchange becomes one JSON line in ``<run_dir>/ledger.jsonl``; each image
sent is stored once as ``<run_dir>/images/<sha256>.png``. :class:`~crisp.backends.recording.RecordingClient`
wraps any :class:`~crisp.backends.vlm.VLMClient` (a scripted one included), checks
the :class:`Budget` before each call and records the exchange after it.
"""

from __future__ import annotations

import json
import os
import threading
import time
import uuid
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import attrs

from crisp.backends.vlm import Reply, Request
from crisp.errors import ArtifactError, BudgetExceeded
from crisp.fileio import write_bytes_atomic
from crisp.secrets import scrub, scrub_obj

# fdatasync flushes the appended bytes and the file size (all a reader needs) and
# skips timestamps, at a fraction of fsync's cost.
_sync = getattr(os, "fdatasync", os.fsync)


@attrs.frozen
class StageTotals:
    """What the exchanges of one stage (or a whole run) added up to.

    Attributes:
        calls: exchanges, cached and failed ones included.
        cached: exchanges answered from the disk cache.
        failed: exchanges that ended in an error.
        images: images carried by the requests (the paper's "# VLM input images").
        attempts: provider requests actually made (retries included, cache hits 0).
        tokens_in: prompt tokens reported by the provider (cache hits excluded).
        tokens_out: completion tokens reported by the provider (cache hits excluded).
        cost: US dollars of the exchanges whose cost is known.
        unknown_cost: exchanges whose cost is unknown (so ``cost`` is a lower bound).
        latency_s: summed call latency.
    """

    calls: int = 0
    cached: int = 0
    failed: int = 0
    images: int = 0
    attempts: int = 0
    tokens_in: int = 0
    tokens_out: int = 0
    cost: float = 0.0
    unknown_cost: int = 0
    latency_s: float = 0.0

    def add(self, line: dict[str, Any]) -> StageTotals:
        cost = line.get("cost")
        known = isinstance(cost, int | float)
        fresh = not line.get("cached")  # a cache hit spends no tokens
        return StageTotals(
            calls=self.calls + 1,
            cached=self.cached + bool(line.get("cached")),
            failed=self.failed + bool(line.get("error")),
            images=self.images + int(line.get("images") or 0),
            attempts=self.attempts + int(line.get("attempts") or 0),
            tokens_in=self.tokens_in + fresh * int(line.get("tokens_in") or 0),
            tokens_out=self.tokens_out + fresh * int(line.get("tokens_out") or 0),
            cost=self.cost + (float(cost) if known else 0.0),
            unknown_cost=self.unknown_cost + (not known),
            latency_s=self.latency_s + float(line.get("latency_s") or 0.0),
        )


@attrs.frozen
class LedgerTotals:
    """Totals of a run: overall, per stage, and wall time.

    Attributes:
        run: totals over every exchange.
        stages: totals per stage name.
        wall_s: wall time spanned by the calls, summed over ledger sessions
            (a resumed run adds its sessions).

    >>> LedgerTotals().to_dict()["run"]["calls"]
    0
    """

    run: StageTotals = StageTotals()
    stages: dict[str, StageTotals] = attrs.field(factory=dict)
    wall_s: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        return attrs.asdict(self)


@attrs.frozen
class Budget:
    """Limits of a run; None means unlimited. Checked before every call.

    Attributes:
        max_calls: exchanges (cache hits included).
        max_images: images sent.
        max_cost: US dollars of known cost.
        max_wall_s: seconds of wall time (earlier sessions plus this one).

    >>> Budget(max_calls=2).exceeded(LedgerTotals(), next_images=0, elapsed_s=0.0)
    ''
    """

    max_calls: int | None = attrs.field(default=None, validator=attrs.validators.optional(
        attrs.validators.ge(0)))
    max_images: int | None = attrs.field(default=None, validator=attrs.validators.optional(
        attrs.validators.ge(0)))
    max_cost: float | None = attrs.field(default=None, validator=attrs.validators.optional(
        attrs.validators.ge(0)))
    max_wall_s: float | None = attrs.field(default=None, validator=attrs.validators.optional(
        attrs.validators.ge(0)))

    def exceeded(self, totals: LedgerTotals, *, next_images: int, elapsed_s: float,
                 in_flight_calls: int = 0, in_flight_images: int = 0) -> str:
        """Why the next call (with ``next_images`` images) would break the budget, or ""."""
        calls = totals.run.calls + in_flight_calls
        images = totals.run.images + in_flight_images
        if self.max_calls is not None and calls + 1 > self.max_calls:
            return f"max_calls={self.max_calls} reached ({calls} calls made)"
        if self.max_images is not None and images + next_images > self.max_images:
            return (f"max_images={self.max_images} would be passed ({images} sent, "
                    f"the next call has {next_images})")
        if self.max_cost is not None and totals.run.cost >= self.max_cost:
            return f"max_cost={self.max_cost} reached (${totals.run.cost:.4f} spent)"
        if self.max_wall_s is not None and elapsed_s >= self.max_wall_s:
            return f"max_wall_s={self.max_wall_s} reached ({elapsed_s:.1f} s elapsed)"
        return ""


class Ledger:
    """Appends every exchange to ``<directory>/ledger.jsonl`` and keeps totals.

    Re-opening a directory with a ledger continues it: totals include earlier lines.
    Thread-safe; share one ledger between all clients of a run.

    Args:
        directory: the run directory.
        store_images: write each image once to ``<directory>/images/<sha256>.png``.

    >>> import tempfile
    >>> ledger = Ledger(tempfile.mkdtemp())
    >>> ledger.record(Request("critic", "hi"), Reply("ok", model="m", cost=0.5))
    >>> ledger.totals().stages["critic"].cost
    0.5
    """

    def __init__(self, directory: str | os.PathLike[str], *, store_images: bool = True) -> None:
        self.directory = Path(directory)
        self.path = self.directory / "ledger.jsonl"
        self.images_dir = self.directory / "images"
        self.store_images = store_images
        self.session = uuid.uuid4().hex[:12]
        self._lock = threading.Lock()
        self._opened = time.monotonic()
        self._run = StageTotals()
        self._stages: dict[str, StageTotals] = {}
        self._spans: dict[str, list[float]] = {}
        self._seq = 0
        self._in_flight = [0, 0]  # calls, images reserved but not yet recorded
        try:
            self.directory.mkdir(parents=True, exist_ok=True)
            if self.path.exists():
                self._load()
        except OSError as e:
            raise ArtifactError(f"cannot open ledger {self.path}: {e}") from e

    def _load(self) -> None:
        with open(self.path, encoding="utf-8") as f:
            for n, raw in enumerate(f, 1):
                if not raw.strip():
                    continue
                if not raw.endswith("\n"):  # torn final line of a crashed run
                    break
                try:
                    line = json.loads(raw)
                except ValueError as e:
                    raise ArtifactError(
                        f"ledger {self.path} line {n} is not JSON ({e}); "
                        "fix or truncate that line to resume the run"
                    ) from None
                self._account(line)

    def _account(self, line: dict[str, Any]) -> None:
        self._seq = max(self._seq, int(line.get("seq", 0)))
        if line.get("refused"):
            return
        stage = str(line.get("stage", ""))
        self._run = self._run.add(line)
        self._stages[stage] = self._stages.get(stage, StageTotals()).add(line)
        t0 = float(line.get("t_start") or 0.0)
        t1 = t0 + float(line.get("latency_s") or 0.0)
        span = self._spans.setdefault(str(line.get("session", "")), [t0, t1])
        span[0], span[1] = min(span[0], t0), max(span[1], t1)

    def totals(self) -> LedgerTotals:
        """Totals so far (earlier sessions of a resumed run included)."""
        with self._lock:
            wall = sum(b - a for a, b in self._spans.values())
            return LedgerTotals(run=self._run, stages=dict(self._stages), wall_s=wall)

    def elapsed_s(self) -> float:
        """Wall time of earlier sessions plus the time since this ledger was opened."""
        with self._lock:
            earlier = sum(b - a for s, (a, b) in self._spans.items() if s != self.session)
        return earlier + (time.monotonic() - self._opened)

    def reserve(self, request: Request, budget: Budget | None, *, model: str = "") -> None:
        """Count ``request`` as in flight, or raise BudgetExceeded (recording the refusal).

        Calls in flight count against the budget, so concurrent calls cannot overshoot it.
        """
        n = len(request.images)
        with self._lock:
            wall = sum(b - a for s, (a, b) in self._spans.items() if s != self.session)
            elapsed = wall + time.monotonic() - self._opened
            totals = LedgerTotals(run=self._run)
            why = "" if budget is None else budget.exceeded(
                totals, next_images=n, elapsed_s=elapsed,
                in_flight_calls=self._in_flight[0], in_flight_images=self._in_flight[1])
            if not why:
                self._in_flight[0] += 1
                self._in_flight[1] += n
                return
        self.record(request, model=model, refused=why)
        raise BudgetExceeded(
            f"budget {why} before a call of stage '{request.stage}'; the calls made so far "
            f"are in {self.path}. Raise the Budget limit to go on.")

    def release(self, request: Request) -> None:
        """End the reservation made by :meth:`reserve`."""
        with self._lock:
            self._in_flight[0] -= 1
            self._in_flight[1] -= len(request.images)

    def record(self, request: Request, reply: Reply | None = None, *, model: str = "",
               error: BaseException | None = None, t_start: float | None = None,
               latency_s: float | None = None, refused: str = "") -> None:
        """Append one exchange (a reply, an error, or a call the budget refused)."""
        latency = reply.latency_s if reply is not None else (latency_s or 0.0)
        line: dict[str, Any] = {
            "seq": 0,
            "session": self.session,
            "time": datetime.now(UTC).isoformat(timespec="milliseconds"),
            "t_start": t_start if t_start is not None else time.time() - latency,
            "stage": request.stage,
            "model": reply.model if reply is not None and reply.model else model,
            "messages": [m.to_dict() for m in request.messages],
            "schema": request.schema,
            "image_hashes": request.image_hashes,
            "images": len(request.images),
            "reply": reply.text if reply is not None else None,
            "parsed": reply.parsed if reply is not None else None,
            "tokens_in": reply.tokens_in if reply is not None else None,
            "tokens_out": reply.tokens_out if reply is not None else None,
            "cost": (reply.to_dict()["cost"] if reply is not None else
                     "unknown" if error is not None and not refused else 0.0),
            "latency_s": latency,
            "cached": bool(reply.cached) if reply is not None else False,
            "attempts": reply.attempts if reply is not None else
                        (0 if refused else int(getattr(error, "attempts", 1))),
            "error": scrub(f"{type(error).__name__}: {error}") if error is not None else None,
        }
        if refused:
            line["refused"] = refused
        if self.store_images:
            for img in request.images:
                target = self.images_dir / f"{img.sha256}.png"
                if not target.exists():
                    write_bytes_atomic(target, img.png)
        with self._lock:
            self._seq += 1
            line["seq"] = self._seq
            data = json.dumps(scrub_obj(line), ensure_ascii=False, default=str) + "\n"
            try:
                with open(self.path, "a", encoding="utf-8") as f:
                    f.write(data)
                    f.flush()
                    _sync(f.fileno())
            except OSError as e:
                raise ArtifactError(f"cannot append to ledger {self.path}: {e}") from e
            self._account(line)
