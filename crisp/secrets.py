"""Scrub API keys and auth tokens from text before crisp writes or raises it.

Whatever crisp writes (ledger lines, cache entries) or puts in an error message
passes through :func:`scrub` first, so a key that a provider echoes back, or a
key pasted into a prompt, never reaches disk.
"""

from __future__ import annotations

import os
import re
from collections.abc import Mapping
from typing import Any

REDACTED = "[REDACTED]"

# Shapes of common provider keys and auth headers.
_PATTERNS = [
    re.compile(r"\bsk-[A-Za-z0-9_\-]{8,}"),  # OpenAI / Anthropic (sk-ant-...) style
    re.compile(r"(?i)\bbearer\s+[A-Za-z0-9_\-\.=:/+]{8,}"),
    re.compile(r"\bAIza[0-9A-Za-z_\-]{20,}"),  # Google API keys
    re.compile(r"\b(?:AKIA|ASIA)[0-9A-Z]{16}\b"),  # AWS access key ids
    re.compile(r"(?i)\b(?:api[_-]?key|x-api-key|authorization)(['\"]?\s*[:=]\s*['\"]?)[^\s'\",}]{6,}"),
]

_SECRET_ENV_SUFFIXES = ("_API_KEY", "_KEY", "_TOKEN", "_SECRET", "_SECRET_ACCESS_KEY")
_MIN_SECRET_LEN = 6  # shorter env values are too likely to be ordinary words


def secret_env_values(environ: Mapping[str, str] | None = None) -> list[str]:
    """Values of environment variables whose names look like secrets.

    Args:
        environ: the environment to read; ``os.environ`` by default.

    Returns:
        The values, longest first, skipping ones shorter than 6 characters.
    """
    env = os.environ if environ is None else environ
    values = {
        v
        for k, v in env.items()
        if k.upper().endswith(_SECRET_ENV_SUFFIXES) and len(v) >= _MIN_SECRET_LEN
    }
    return sorted(values, key=len, reverse=True)


def scrub(text: str, environ: Mapping[str, str] | None = None) -> str:
    """``text`` with anything that looks like a key or token replaced by ``[REDACTED]``.

    >>> scrub("auth: Bearer abcdefgh12345678 ok")
    'auth: [REDACTED] ok'
    """
    if not text:
        return text
    for value in secret_env_values(environ):
        if value in text:
            text = text.replace(value, REDACTED)
    for i, pattern in enumerate(_PATTERNS):
        if i == len(_PATTERNS) - 1:  # keep the "api_key=" label, drop the value
            text = pattern.sub(lambda m: m.group(0)[: m.end(1) - m.start(0)] + REDACTED, text)
        else:
            text = pattern.sub(REDACTED, text)
    return text


def scrub_obj(obj: Any, environ: Mapping[str, str] | None = None) -> Any:
    """A copy of a JSON-able object with every string passed through :func:`scrub`."""
    env = dict(os.environ if environ is None else environ)
    return _scrub_obj(obj, env)


def _scrub_obj(obj: Any, env: Mapping[str, str]) -> Any:
    if isinstance(obj, str):
        return scrub(obj, env)
    if isinstance(obj, Mapping):
        return {k: _scrub_obj(v, env) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_scrub_obj(v, env) for v in obj]
    return obj
