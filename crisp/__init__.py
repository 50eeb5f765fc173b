"""crisp: a robot's inner critic for social behaviours."""

from crisp.errors import (
    ArtifactError,
    BudgetExceeded,
    CrispError,
    ModelCallError,
    ModelOutputError,
    ProgramError,
    RenderError,
    RobotLoadError,
    UnknownNameError,
)

__version__ = "0.1.0"

__all__ = [
    "ArtifactError",
    "BudgetExceeded",
    "CrispError",
    "ModelCallError",
    "ModelOutputError",
    "ProgramError",
    "RenderError",
    "RobotLoadError",
    "UnknownNameError",
    "__version__",
]
