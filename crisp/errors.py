"""One exception tree for everything crisp raises on purpose.

Every message names the thing that is wrong and, where there is one, the fix.
The CLI prints ``str(error)`` on one line and exits with status 2.
"""

from __future__ import annotations


class CrispError(Exception):
    """Base of every error crisp raises deliberately."""


class RobotLoadError(CrispError):
    """A robot source could not be found, read or compiled."""


class UnknownNameError(CrispError, KeyError):
    """A name (robot, joint, stage, preset...) is not among the known ones."""

    def __str__(self) -> str:  # KeyError would repr() the message
        return str(self.args[0]) if self.args else ""


class ProgramError(CrispError):
    """A plan or motion program is invalid for the robot it targets."""


class RenderError(CrispError):
    """Offscreen rendering could not be set up or failed."""


class ModelOutputError(CrispError):
    """A model's reply could not be turned into the expected record.

    Attributes:
        stage: the pipeline stage that asked.
        raw: the last raw reply text, kept for inspection.
    """

    def __init__(self, message: str, *, stage: str = "", raw: str = "") -> None:
        super().__init__(message)
        self.stage = stage
        self.raw = raw


class ModelCallError(CrispError):
    """A call to a model provider failed (authentication, bad request, retries exhausted)."""


class BudgetExceeded(CrispError):
    """A run hit one of its budgets (calls, images, cost, wall time, replans)."""


class ArtifactError(CrispError):
    """A run directory cannot be written, read, resumed or replayed."""


def close_matches(name: str, known: list[str] | tuple[str, ...], n: int = 5) -> list[str]:
    """The known names closest to ``name`` (for "did you mean" messages)."""
    import difflib

    return difflib.get_close_matches(name, list(known), n=n, cutoff=0.5)


class TransientModelError(ModelCallError):
    """A model call failed in a way that may pass on retry (timeout, rate limit, 5xx).

    Raised once a client's own retries are used up, and by ScriptedVLM's injected faults.

    Attributes:
        kind: "timeout", "rate_limit", "server_error" or "connection".
        retry_after: seconds the provider asked to wait, if it said.
    """

    def __init__(self, message: str, *, kind: str = "", retry_after: float | None = None) -> None:
        super().__init__(message)
        self.kind = kind
        self.retry_after = retry_after
