"""Between crisp and LiteLLM: importing it offline, the wire format of messages, and what
its exceptions mean (retry or not, and the message a user can act on)."""

from __future__ import annotations

import os
import time
from email.utils import parsedate_to_datetime
from typing import Any

from crisp.backends.images import png_data_uri
from crisp.backends.structured import schema_prompt
from crisp.backends.vlm import ImagePart, Message, Request, TextPart
from crisp.errors import ModelCallError, TransientModelError
from crisp.secrets import scrub


def import_litellm() -> Any:
    """Import LiteLLM set up for offline use (local cost map, no telemetry)."""
    os.environ.setdefault("LITELLM_LOCAL_MODEL_COST_MAP", "True")
    import litellm

    litellm.telemetry = False
    litellm.suppress_debug_info = True
    return litellm


def parse_retry_after(headers: Any) -> float | None:
    """Seconds to wait from ``retry-after-ms`` / ``Retry-After`` headers, or None.

    >>> parse_retry_after({"retry-after": "3"}), parse_retry_after({"retry-after-ms": "250"})
    (3.0, 0.25)
    """
    if not headers:
        return None
    try:
        lower = {str(k).lower(): str(v) for k, v in dict(headers).items()}
    except (TypeError, ValueError):
        return None
    try:
        if "retry-after-ms" in lower:
            return max(0.0, float(lower["retry-after-ms"]) / 1000.0)
        if "retry-after" in lower:
            value = lower["retry-after"].strip()
            try:
                return max(0.0, float(value))
            except ValueError:
                return max(0.0, parsedate_to_datetime(value).timestamp() - time.time())
    except (TypeError, ValueError, OverflowError):
        return None
    return None


def wire_messages(request: Request, *, schema_in_prompt: bool, detail: str) -> list[dict[str, Any]]:
    """OpenAI-style chat messages: text, and images as base64 PNG data URIs."""
    messages = list(request.messages)
    if schema_in_prompt:
        hint = TextPart(schema_prompt(request.schema or {}))
        users = [i for i, m in enumerate(messages) if m.role == "user"]
        if users:
            m = messages[users[-1]]
            messages[users[-1]] = Message(m.role, m.parts + (hint,))
        else:
            messages.append(Message("user", [hint]))
    wire = []
    for m in messages:
        if all(isinstance(p, TextPart) for p in m.parts):
            wire.append({"role": m.role, "content": m.text})
            continue
        content = []
        for p in m.parts:
            if isinstance(p, ImagePart):
                url = {"url": png_data_uri(p.png), "detail": p.detail or detail}
                content.append({"type": "image_url", "image_url": url})
            else:
                content.append({"type": "text", "text": p.text})
        wire.append({"role": m.role, "content": content})
    return wire


def classify_error(exc: Exception, *, model: str, stage: str, api_base: str | None, timeout: float,
               missing_keys) -> ModelCallError:
    """The crisp error for a failed attempt; a TransientModelError may be retried."""
    litellm = import_litellm()
    msg = scrub(str(exc)).replace("litellm.", "")[:600]
    where = f"model '{model}' (stage '{stage}')"
    if "Missing credentials" in msg or isinstance(
        exc, litellm.AuthenticationError | litellm.PermissionDeniedError
    ):
        missing = missing_keys()
        if missing and (api_base is None or isinstance(exc, litellm.AuthenticationError)):
            return ModelCallError(
                f"{' / '.join(missing)} is not set for model '{model}'; export it "
                "in the environment (crisp never takes keys as arguments)"
            )
        return ModelCallError(
            f"authentication failed for {where}: {msg}. Check the provider's API key "
            "in the environment and that it may use this model"
        )
    if isinstance(exc, litellm.Timeout):
        return TransientModelError(f"{where} timed out after {timeout} s: {msg}",
                                   kind="timeout")
    if isinstance(exc, litellm.RateLimitError):
        headers = getattr(exc, "litellm_response_headers", None) or getattr(
            getattr(exc, "response", None), "headers", None)
        return TransientModelError(f"{where} is rate limited: {msg}", kind="rate_limit",
                                   retry_after=parse_retry_after(headers))
    if isinstance(exc, litellm.BadRequestError | litellm.NotFoundError
                  | litellm.UnprocessableEntityError):
        return ModelCallError(
            f"{where} rejected the request (not retried): {msg}. Check the model name, "
            "its image/schema support and the request's size"
        )
    if isinstance(exc, litellm.APIConnectionError):
        return TransientModelError(f"cannot reach {where} at {api_base or 'provider'}:"
                                   f" {msg}", kind="connection")
    status = getattr(exc, "status_code", None)
    if isinstance(exc, litellm.InternalServerError | litellm.ServiceUnavailableError
                  | litellm.BadGatewayError) or (isinstance(status, int) and status >= 500):
        return TransientModelError(f"{where} had a server error: {msg}", kind="server_error")
    return ModelCallError(f"{where} failed: {type(exc).__name__}: {msg}")
