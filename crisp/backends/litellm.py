"""Any model LiteLLM speaks (OpenAI, Anthropic, Gemini, Azure, Bedrock, Ollama, vLLM...).

API keys are read from the environment by LiteLLM itself; crisp never stores
them. LiteLLM is imported lazily on first use, with its local cost map and
without telemetry, so nothing reaches the network but the configured endpoint.
"""

from __future__ import annotations

import asyncio
import os
import random
import threading
import time
import weakref
from typing import Any

from crisp.backends.litellm_wire import classify_error, import_litellm, wire_messages
from crisp.backends.vlm import Reply, Request, VLMClient
from crisp.cache import ReplyCache, cache_key
from crisp.errors import CrispError, ModelCallError, TransientModelError

_NO_KEY = "crisp-no-key"  # sent to keyless local servers (Ollama, vLLM) that ignore it


class LiteLLMClient(VLMClient):
    """A model reached through LiteLLM.

    Args:
        model: LiteLLM model string, e.g. "gpt-4o", "anthropic/claude-3-5-sonnet-20240620",
            "ollama/llava", or "openai/<name>" with ``api_base`` for an OpenAI-compatible server.
        api_base: endpoint URL of a local or proxy server; None uses the provider's.
        temperature: default sampling temperature (the paper used 0).
        timeout: seconds per attempt.
        max_retries: retries after a timeout, rate limit (429), 5xx or connection error.
        backoff_base: first backoff in seconds; doubles each retry, with jitter.
        backoff_max: cap on one wait (``Retry-After`` included).
        cache_dir: directory of the reply cache; None disables caching.
        refresh: ask the model even when cached, and overwrite the entry.
        max_concurrency: simultaneous calls in flight (sync and async each).
        image_detail: default ``detail`` of image parts ("auto", "low", "high").
        supports_images: override LiteLLM's capability table (None: ask it; a model
            the table does not know is assumed to accept images).
        supports_schema: override whether JSON-schema ``response_format`` is used
            (None: ask LiteLLM's table; otherwise the schema goes in the prompt).
        params: extra LiteLLM arguments (e.g. ``{"api_version": "2024-06-01"}``);
            never an API key.

    >>> client = LiteLLMClient("openai/llava", api_base="http://127.0.0.1:8000/v1")
    >>> client.model
    'openai/llava'
    """

    def __init__(
        self,
        model: str,
        *,
        api_base: str | None = None,
        temperature: float = 0.0,
        timeout: float = 60.0,
        max_retries: int = 4,
        backoff_base: float = 1.0,
        backoff_max: float = 60.0,
        cache_dir: str | os.PathLike[str] | None = None,
        refresh: bool = False,
        max_concurrency: int = 4,
        image_detail: str = "auto",
        supports_images: bool | None = None,
        supports_schema: bool | None = None,
        params: dict[str, Any] | None = None,
    ) -> None:
        if not model or not isinstance(model, str):
            raise CrispError("LiteLLMClient needs a model name such as 'gpt-4o'")
        if max_retries < 0 or max_concurrency < 1 or timeout <= 0:
            raise CrispError(
                f"LiteLLMClient({model!r}): need max_retries >= 0, max_concurrency >= 1 and "
                f"timeout > 0 (got {max_retries}, {max_concurrency}, {timeout})"
            )
        if image_detail not in ("auto", "low", "high"):
            raise CrispError(f"image_detail must be 'auto', 'low' or 'high', not {image_detail!r}")
        bad = [k for k in (params or {}) if "key" in k.lower() or "token" in k.lower()]
        if bad:
            raise CrispError(
                f"LiteLLMClient does not take credentials ({', '.join(bad)}); set the "
                "provider's environment variable (e.g. OPENAI_API_KEY) instead"
            )
        self._model = model
        self.api_base = api_base
        self.temperature = float(temperature)
        self.timeout = float(timeout)
        self.max_retries = int(max_retries)
        self.backoff_base = float(backoff_base)
        self.backoff_max = float(backoff_max)
        self.max_concurrency = int(max_concurrency)
        self.image_detail = image_detail
        self.params = dict(params or {})
        self.cache = ReplyCache(cache_dir, read=not refresh) if cache_dir is not None else None
        self._images_override = supports_images
        self._schema_override = supports_schema
        self._caps: dict[str, bool] = {}
        self._rng = random.Random()
        self._thread_sem = threading.BoundedSemaphore(self.max_concurrency)
        self._loop_sems: weakref.WeakKeyDictionary[Any, asyncio.Semaphore] = (
            weakref.WeakKeyDictionary()
        )

    def __repr__(self) -> str:
        return f"LiteLLMClient(model={self._model!r}, api_base={self.api_base!r})"

    def describe(self) -> dict[str, Any]:
        """JSON-able settings of this client, for run records (no credentials)."""
        return {
            "model": self._model, "api_base": self.api_base, "temperature": self.temperature,
            "timeout": self.timeout, "max_retries": self.max_retries,
            "max_concurrency": self.max_concurrency, "image_detail": self.image_detail,
            "supports_images": self.supports_images, "supports_schema": self.supports_schema,
            "cache_dir": str(self.cache.directory) if self.cache else None,
        }

    @property
    def model(self) -> str:
        return self._model

    def _capability(self, name: str) -> bool:
        if name not in self._caps:
            litellm = import_litellm()
            try:
                litellm.get_model_info(self._model)
                known = True
            except Exception:
                known = False
            check = (litellm.supports_vision if name == "images"
                     else litellm.supports_response_schema)
            try:
                value = bool(check(model=self._model))
            except Exception:
                value = False
            # Unknown models (local servers): assume images work, put schemas in the prompt.
            self._caps[name] = value or (name == "images" and not known)
        return self._caps[name]

    @property
    def supports_images(self) -> bool:
        if self._images_override is not None:
            return self._images_override
        return self._capability("images")

    @property
    def supports_schema(self) -> bool:
        if self._schema_override is not None:
            return self._schema_override
        return self._capability("schema")

    # -- request building -------------------------------------------------------------

    def _prepare(self, request: Request) -> tuple[dict[str, Any], str | None, Reply | None]:
        if request.images and not self.supports_images:
            raise CrispError(
                f"stage '{request.stage}' sends {len(request.images)} image(s) but model "
                f"'{self._model}' does not accept images according to LiteLLM's tables; "
                "use a vision model, or pass supports_images=True if the table is wrong"
            )
        native = request.schema is not None and self.supports_schema
        mode = "native" if native else "prompt" if request.schema is not None else "text"
        temperature = self.temperature if request.temperature is None else request.temperature
        key = None
        if self.cache is not None:
            key = self._cache_key(request)
            hit = self.cache.get(key)
            if hit is not None:
                return {}, key, hit
        kwargs: dict[str, Any] = dict(self.params)
        kwargs.update(
            model=self._model,
            messages=wire_messages(request, schema_in_prompt=mode == "prompt",
                                   detail=self.image_detail),
            temperature=temperature,
            timeout=self.timeout,
            num_retries=0,  # crisp retries itself
            max_retries=0,  # ... and so must the provider SDK not
        )
        if self.api_base is not None:
            kwargs["api_base"] = self.api_base
            if self._missing_keys():
                kwargs["api_key"] = _NO_KEY
        if request.max_tokens is not None:
            kwargs["max_tokens"] = request.max_tokens
        if native:
            kwargs["response_format"] = {
                "type": "json_schema",
                "json_schema": {"name": f"{request.stage}_reply"[:64], "schema": request.schema},
            }
        return kwargs, key, None

    def _cache_key(self, request: Request) -> str:
        temperature = self.temperature if request.temperature is None else request.temperature
        native = request.schema is not None and self.supports_schema
        mode = "native" if native else "prompt" if request.schema is not None else "text"
        return cache_key(self._model, request, temperature, api_base=self.api_base,
                         detail=self.image_detail, schema_mode=mode, params=self.params)

    def forget(self, request: Request) -> None:
        """Drop the cached reply to ``request`` (it was rejected: a re-run must ask again)."""
        if self.cache is not None:
            self.cache.path(self._cache_key(request)).unlink(missing_ok=True)

    def _missing_keys(self) -> list[str]:
        try:
            env = import_litellm().validate_environment(model=self._model)
            return [str(k) for k in env.get("missing_keys") or []]
        except Exception:
            return []

    # -- errors and retries -----------------------------------------------------------

    def _classify(self, exc: Exception, request: Request, attempt: int) -> ModelCallError:
        """The crisp error for a failed attempt; a TransientModelError may be retried."""
        return classify_error(exc, model=self._model, stage=request.stage, api_base=self.api_base,
                              timeout=self.timeout, missing_keys=self._missing_keys)

    def _delay(self, error: ModelCallError, attempt: int) -> float | None:
        """Seconds to wait before the next attempt, or None to give up."""
        if not isinstance(error, TransientModelError) or attempt > self.max_retries:
            return None
        backoff = self.backoff_base * (2 ** (attempt - 1)) * (0.5 + 0.5 * self._rng.random())
        wait = error.retry_after if error.retry_after is not None else backoff
        return min(wait, self.backoff_max)

    def _finish(self, request: Request, resp: Any, key: str | None, attempts: int,
                start: float) -> Reply:
        litellm = import_litellm()
        try:
            text = resp.choices[0].message.content or ""
        except (AttributeError, IndexError, TypeError):
            raise ModelCallError(
                f"model '{self._model}' returned no choices for stage '{request.stage}'"
            ) from None
        usage = getattr(resp, "usage", None)
        hidden = getattr(resp, "_hidden_params", None) or {}
        cost = hidden.get("response_cost")
        if cost is None and "response_cost" not in hidden:  # LiteLLM did not try to price it
            try:
                cost = float(litellm.completion_cost(completion_response=resp))
            except Exception:
                cost = None
        reply = Reply(
            str(text),
            model=str(getattr(resp, "model", None) or self._model),
            tokens_in=getattr(usage, "prompt_tokens", None),
            tokens_out=getattr(usage, "completion_tokens", None),
            images=len(request.images),
            cost=cost,
            latency_s=time.perf_counter() - start,
            attempts=attempts,
        )
        if self.cache is not None and key is not None:
            self.cache.put(key, reply, stage=request.stage)
        return reply

    def _failed(self, error: ModelCallError, attempts: int, start: float) -> ModelCallError:
        error.attempts = attempts  # type: ignore[attr-defined]  # read by the ledger
        error.latency_s = time.perf_counter() - start  # type: ignore[attr-defined]
        return error

    # -- calls ------------------------------------------------------------------------

    def complete(self, request: Request) -> Reply:
        start = time.perf_counter()
        kwargs, key, hit = self._prepare(request)
        if hit is not None:
            return hit
        litellm = import_litellm()
        attempt = 0
        while True:
            attempt += 1
            try:
                with self._thread_sem:
                    resp = litellm.completion(**kwargs)
            except Exception as exc:
                error = self._classify(exc, request, attempt)
                wait = self._delay(error, attempt)
                if wait is None:
                    raise self._failed(error, attempt, start) from None
                time.sleep(wait)
                continue
            return self._finish(request, resp, key, attempt, start)

    def _loop_semaphore(self) -> asyncio.Semaphore:
        loop = asyncio.get_running_loop()
        sem = self._loop_sems.get(loop)
        if sem is None:
            sem = self._loop_sems[loop] = asyncio.Semaphore(self.max_concurrency)
        return sem

    async def acomplete(self, request: Request) -> Reply:
        start = time.perf_counter()
        kwargs, key, hit = self._prepare(request)
        if hit is not None:
            return hit
        litellm = import_litellm()
        sem = self._loop_semaphore()
        attempt = 0
        while True:
            attempt += 1
            try:
                async with sem:
                    resp = await litellm.acompletion(**kwargs)
            except Exception as exc:
                error = self._classify(exc, request, attempt)
                wait = self._delay(error, attempt)
                if wait is None:
                    raise self._failed(error, attempt, start) from None
                await asyncio.sleep(wait)  # other calls go on meanwhile
                continue
            return self._finish(request, resp, key, attempt, start)
