"""Disk cache of model replies, keyed on everything that determines the answer.

The key covers the model, temperature, reply limit, schema, the text of every
message and the content hash of every image (never the base64 string), plus
any client settings passed as ``extra``. Entries are small JSON files written
atomically, so concurrent runs sharing a cache directory never see half files.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Any

import attrs

from crisp.backends.vlm import Reply, Request
from crisp.errors import CrispError
from crisp.fileio import write_bytes_atomic
from crisp.secrets import scrub_obj

KEY_VERSION = 1


def cache_key(model: str, request: Request, temperature: float, **extra: Any) -> str:
    """Hex sha256 identifying a request's answer.

    Args:
        model: the model name.
        request: the request; its stage name is *not* part of the key (two stages
            asking the same thing get the same answer).
        temperature: the effective temperature.
        **extra: other settings that change the reply (image detail, schema mode...).

    >>> a = cache_key("m", Request("x", "hi"), 0.0)
    >>> a == cache_key("m", Request("y", "hi"), 0.0), a == cache_key("m", Request("x", "ho"), 0.0)
    (True, False)
    """
    body = {
        "v": KEY_VERSION,
        "model": model,
        "temperature": temperature,
        "max_tokens": request.max_tokens,
        "schema": request.schema,
        "messages": [
            {
                "role": m.role,
                "parts": [
                    {"image": p.sha256, "detail": p.detail} if hasattr(p, "sha256") else p.to_dict()
                    for p in m.parts
                ],
            }
            for m in request.messages
        ],
        "extra": extra,
    }
    blob = json.dumps(body, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(blob.encode()).hexdigest()


class ReplyCache:
    """Replies on disk under ``directory/<key[:2]>/<key>.json``.

    Args:
        directory: where entries live (created on first write).
        read: answer from existing entries; False (``refresh``) re-asks the model
            and overwrites them.
        write: store new replies.

    >>> import tempfile
    >>> cache = ReplyCache(tempfile.mkdtemp())
    >>> cache.put("ab" * 32, Reply("hello", model="m"))
    >>> cache.get("ab" * 32).text
    'hello'
    """

    def __init__(self, directory: str | os.PathLike[str], *, read: bool = True,
                 write: bool = True) -> None:
        self.directory = Path(directory)
        self.read = read
        self.write = write
        if self.directory.exists() and not self.directory.is_dir():
            raise CrispError(f"cache directory {self.directory} exists and is not a directory")

    def path(self, key: str) -> Path:
        return self.directory / key[:2] / f"{key}.json"

    def get(self, key: str) -> Reply | None:
        """The stored reply for ``key`` (``cached=True``, ``attempts=0``, cost 0), or None.

        A missing, unreadable or corrupt entry is a miss.
        """
        if not self.read:
            return None
        try:
            entry = json.loads(self.path(key).read_text(encoding="utf-8"))
            reply = Reply.from_dict(entry["reply"])
        except (OSError, ValueError, KeyError, TypeError):
            return None
        return attrs.evolve(reply, cached=True, attempts=0, cost=0.0, latency_s=0.0)

    def put(self, key: str, reply: Reply, *, stage: str = "") -> None:
        """Store ``reply`` (secrets scrubbed) under ``key``."""
        if not self.write:
            return
        entry = scrub_obj({"key": key, "stage": stage, "reply": reply.to_dict()})
        data = json.dumps(entry, ensure_ascii=False).encode("utf-8")
        try:
            write_bytes_atomic(self.path(key), data, durable=False)
        except OSError as e:
            raise CrispError(
                f"cannot write cache entry under {self.directory}: {e}; "
                "fix the directory's permissions or run without a cache"
            ) from e
