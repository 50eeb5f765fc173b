"""Records exchanged with a (vision-)language model and the client interface.

A :class:`Request` is what a pipeline stage asks; a :class:`Reply` is what came
back, with its accounting. :class:`VLMClient` is the one interface every model
backend implements (LiteLLM, the scripted model, wrappers such as the recorder).
"""

from __future__ import annotations

import abc
import asyncio
from collections.abc import Iterable
from typing import Any, Literal

import attrs

from crisp.backends.images import encode_png, sha256_hex
from crisp.errors import CrispError

Role = Literal["system", "user", "assistant"]
_ROLES = ("system", "user", "assistant")
_DETAILS = (None, "auto", "low", "high")


@attrs.frozen
class TextPart:
    """A piece of message text.

    Attributes:
        text: the text.
    """

    text: str = attrs.field(validator=attrs.validators.instance_of(str))

    def to_dict(self) -> dict[str, Any]:
        return {"text": self.text}


@attrs.frozen
class ImagePart:
    """An image in a message, held as PNG bytes and identified by their sha256.

    Attributes:
        png: the PNG bytes (a numpy uint8 HxWx3 RGB array is encoded on construction).
        detail: the provider's image ``detail`` hint ("auto", "low", "high");
            None uses the client's default.
        sha256: hex content hash of ``png``; two parts are equal when it is.

    >>> import numpy as np
    >>> part = ImagePart(np.zeros((4, 4, 3), np.uint8))
    >>> len(part.sha256)
    64
    """

    png: bytes = attrs.field(converter=encode_png, repr=False, eq=False)
    detail: str | None = attrs.field(default=None, validator=attrs.validators.in_(_DETAILS))
    sha256: str = attrs.field(init=False)

    @sha256.default
    def _hash(self) -> str:
        return sha256_hex(self.png)

    def to_dict(self) -> dict[str, Any]:
        return {"image": self.sha256}


Part = TextPart | ImagePart


def _to_parts(value: Any) -> tuple[Part, ...]:
    single = isinstance(value, str | bytes | bytearray | TextPart | ImagePart)
    items = [value] if single or hasattr(value, "shape") else list(value)
    parts: list[Part] = []
    for item in items:
        if isinstance(item, TextPart | ImagePart):
            parts.append(item)
        elif isinstance(item, str):
            parts.append(TextPart(item))
        else:
            parts.append(ImagePart(item))
    return tuple(parts)


@attrs.frozen
class Message:
    """One chat message: a role and an ordered sequence of text and image parts.

    Attributes:
        role: "system", "user" or "assistant".
        parts: text and image parts; a str, an image, or a list of them is accepted.

    >>> Message("user", "hello").text
    'hello'
    """

    role: str = attrs.field(validator=attrs.validators.in_(_ROLES))
    parts: tuple[Part, ...] = attrs.field(converter=_to_parts)

    @classmethod
    def system(cls, *parts: Any) -> Message:
        return cls("system", list(parts))

    @classmethod
    def user(cls, *parts: Any) -> Message:
        return cls("user", list(parts))

    @classmethod
    def assistant(cls, *parts: Any) -> Message:
        return cls("assistant", list(parts))

    @property
    def text(self) -> str:
        """All text parts joined with newlines."""
        return "\n".join(p.text for p in self.parts if isinstance(p, TextPart))

    @property
    def images(self) -> tuple[ImagePart, ...]:
        return tuple(p for p in self.parts if isinstance(p, ImagePart))

    def to_dict(self) -> dict[str, Any]:
        """JSON-able view: text verbatim, images by content hash."""
        return {"role": self.role, "parts": [p.to_dict() for p in self.parts]}


def _to_messages(value: Iterable[Message] | Message | str) -> tuple[Message, ...]:
    if isinstance(value, str):
        return (Message("user", value),)
    if isinstance(value, Message):
        return (value,)
    return tuple(value)


def _check_messages(_inst: Any, _attr: Any, value: tuple[Message, ...]) -> None:
    if not value:
        raise CrispError("a Request needs at least one message")
    for m in value:
        if not isinstance(m, Message):
            raise CrispError(f"Request.messages holds a {type(m).__name__}; expected Message")


def _check_schema(_inst: Any, _attr: Any, value: dict[str, Any] | None) -> None:
    if value is not None and not isinstance(value, dict):
        raise CrispError(f"Request.schema must be a JSON-schema dict, not {type(value).__name__}")


@attrs.frozen
class Request:
    """What a pipeline stage asks a model.

    Attributes:
        stage: the asking stage's name (used by the ledger, budgets and scripted models).
        messages: the chat, in order; a str becomes one user message.
        schema: JSON schema the reply must satisfy, or None for free text.
        temperature: sampling temperature; None uses the client's.
        max_tokens: reply length limit; None uses the provider's default.

    >>> Request("critic", "Is this wave friendly?").messages[0].role
    'user'
    """

    stage: str = attrs.field(
        validator=[attrs.validators.instance_of(str), attrs.validators.min_len(1)]
    )
    messages: tuple[Message, ...] = attrs.field(converter=_to_messages, validator=_check_messages)
    schema: dict[str, Any] | None = attrs.field(default=None, validator=_check_schema, eq=False)
    temperature: float | None = attrs.field(default=None)
    max_tokens: int | None = attrs.field(default=None)

    @property
    def images(self) -> tuple[ImagePart, ...]:
        return tuple(img for m in self.messages for img in m.images)

    @property
    def image_hashes(self) -> list[str]:
        return [img.sha256 for img in self.images]

    def with_messages(self, *extra: Message) -> Request:
        """A copy with ``extra`` messages appended (used to re-ask)."""
        return attrs.evolve(self, messages=self.messages + tuple(extra))

    def to_dict(self) -> dict[str, Any]:
        """JSON-able view; images appear as content hashes only."""
        return {
            "stage": self.stage,
            "messages": [m.to_dict() for m in self.messages],
            "schema": self.schema,
            "temperature": self.temperature,
            "max_tokens": self.max_tokens,
        }


def _cost(value: Any) -> float | None:
    if value is None or value == "unknown":
        return None
    return float(value)


@attrs.frozen
class Reply:
    """A model's answer and what it cost.

    Attributes:
        text: the reply text as the model sent it.
        parsed: the validated JSON value when the request had a schema (set by
            :func:`crisp.backends.structured.ask_json`), else None.
        model: the model that answered.
        tokens_in: prompt tokens, or None when the provider did not say.
        tokens_out: completion tokens, or None.
        images: how many images the request carried.
        cost: US dollars; None means unknown (never silently 0).
        latency_s: seconds from first attempt to reply, retries included.
        cached: answered from the disk cache without calling the model.
        attempts: provider calls made (1 unless retried; 0 when cached).

    >>> Reply("hi", model="scripted").to_dict()["cost"]
    'unknown'
    """

    text: str = attrs.field(validator=attrs.validators.instance_of(str))
    parsed: Any = None
    model: str = ""
    tokens_in: int | None = None
    tokens_out: int | None = None
    images: int = 0
    cost: float | None = attrs.field(default=None, converter=_cost)
    latency_s: float = 0.0
    cached: bool = False
    attempts: int = 1

    def to_dict(self) -> dict[str, Any]:
        d = attrs.asdict(self)
        d["cost"] = "unknown" if self.cost is None else self.cost
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Reply:
        names = {f.name for f in attrs.fields(cls)}
        return cls(**{k: v for k, v in d.items() if k in names})


class VLMClient(abc.ABC):
    """A (vision-)language model crisp can talk to.

    Subclasses implement :meth:`complete`; :meth:`acomplete` runs it in a thread
    unless overridden with a native async call.

    >>> class Echo(VLMClient):
    ...     def complete(self, request):
    ...         return Reply(request.messages[-1].text, model="echo")
    >>> Echo().complete(Request("demo", "hi")).text
    'hi'
    """

    @abc.abstractmethod
    def complete(self, request: Request) -> Reply:
        """Send ``request`` and return the reply (raises ModelCallError on failure)."""

    async def acomplete(self, request: Request) -> Reply:
        """Async :meth:`complete`."""
        return await asyncio.to_thread(self.complete, request)

    @property
    def model(self) -> str:
        """The model's name as recorded in the ledger."""
        return type(self).__name__

    def forget(self, request: Request) -> None:  # noqa: B027 - optional hook
        """Called when the reply to ``request`` was rejected; a caching client drops it."""

    @property
    def supports_images(self) -> bool:
        """Whether the model accepts image parts."""
        return True

    @property
    def supports_schema(self) -> bool:
        """Whether the model enforces a JSON-schema ``response_format`` itself."""
        return False
