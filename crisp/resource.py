"""Owned resources: ``close()`` once, use as a context manager, safe to garbage-collect."""

from __future__ import annotations

import abc
from typing import Self


class Resource(abc.ABC):
    """Base of objects that hold an OS resource (an offscreen context, worker processes).

    Subclasses implement an idempotent :meth:`close` that also works on an object whose
    ``__init__`` failed half-way (read attributes with ``getattr(self, name, None)``).
    """

    @abc.abstractmethod
    def close(self) -> None:
        """Release the resource; calling it again does nothing."""

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # interpreter shutdown: nothing sensible left to do
            pass
