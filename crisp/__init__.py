"""crisp: a robot's inner critic for social behaviours (CRISP, "The Robot's Inner Critic").

>>> from crisp import Pipeline, Robot
>>> Robot.load("tabletop").profile.groups["head"]
('head_pan', 'head_tilt')
"""

import os as _os
import sys as _sys

# MuJoCo picks its OpenGL platform when it is first imported; without a choice it takes GLFW,
# which needs a display. crisp renders offscreen, so on Linux it defaults to EGL (headless,
# GPU or Mesa) unless the user chose otherwise. This must run before mujoco is imported.
if _sys.platform.startswith("linux"):
    _os.environ.setdefault("MUJOCO_GL", "egl")

from crisp.backends.litellm import LiteLLMClient  # noqa: E402
from crisp.backends.mujoco import MujocoSimulator
from crisp.backends.recording import RecordingClient
from crisp.backends.render import Renderer, RenderSettings
from crisp.backends.scripted import ScriptedVLM
from crisp.backends.simulator import Playback, Simulator
from crisp.backends.structured import aask_json, ask_json
from crisp.backends.vlm import ImagePart, Message, Reply, Request, TextPart, VLMClient
from crisp.behavior import Behavior
from crisp.critics import Critic, Critique, Evaluation, KinematicCritic, Proposal
from crisp.errors import (
    ArtifactError,
    BudgetExceeded,
    CrispError,
    ModelCallError,
    ModelOutputError,
    ProgramError,
    RenderError,
    RobotLoadError,
    TransientModelError,
    UnknownNameError,
)
from crisp.keyframes import KeyframeTime, select_keyframes, temporal_samples
from crisp.ledger import Budget, Ledger, LedgerTotals, StageTotals
from crisp.motion import (
    Clip,
    MotionProgram,
    Oscillation,
    Plan,
    Step,
    StepMotion,
)
from crisp.pipeline import Pipeline, PipelineConfig
from crisp.profile import Follower, Joint, RobotProfile, Uncommandable
from crisp.robot import Robot
from crisp.safety import SafetyReport, safety_report
from crisp.schema import step_motion_schema
from crisp.stages.analyzer import Analyzer
from crisp.stages.codegen import JointCodeGenerator
from crisp.stages.planner import Planner, Translation
from crisp.trajectory import Trajectory, program_to_trajectory
from crisp.visual_dictionary import VisualDictionary, build_visual_dictionary
from crisp.visual_log import Keyframe, VisualLog, capture_visual_log

__version__ = "0.1.0"

__all__ = [
    "Analyzer",
    "ArtifactError",
    "Behavior",
    "Budget",
    "BudgetExceeded",
    "Clip",
    "Critic",
    "Critique",
    "CrispError",
    "Evaluation",
    "Follower",
    "ImagePart",
    "Joint",
    "JointCodeGenerator",
    "Keyframe",
    "KeyframeTime",
    "KinematicCritic",
    "Ledger",
    "LedgerTotals",
    "LiteLLMClient",
    "Message",
    "ModelCallError",
    "ModelOutputError",
    "MotionProgram",
    "MujocoSimulator",
    "Oscillation",
    "Pipeline",
    "PipelineConfig",
    "Plan",
    "Planner",
    "Playback",
    "ProgramError",
    "Proposal",
    "RecordingClient",
    "RenderError",
    "RenderSettings",
    "Renderer",
    "Reply",
    "Request",
    "Robot",
    "RobotLoadError",
    "RobotProfile",
    "SafetyReport",
    "ScriptedVLM",
    "Simulator",
    "StageTotals",
    "Step",
    "StepMotion",
    "TextPart",
    "Trajectory",
    "TransientModelError",
    "Translation",
    "Uncommandable",
    "UnknownNameError",
    "VLMClient",
    "VisualDictionary",
    "VisualLog",
    "__version__",
    "aask_json",
    "ask_json",
    "build_visual_dictionary",
    "capture_visual_log",
    "program_to_trajectory",
    "safety_report",
    "select_keyframes",
    "step_motion_schema",
    "temporal_samples",
]
