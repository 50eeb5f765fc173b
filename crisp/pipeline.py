"""Pipeline: analyzer -> planner -> codegen -> playback (-> evaluator -> refiner), swappable.

>>> from crisp.backends.scripted import ScriptedVLM
>>> pipeline = Pipeline.from_client(ScriptedVLM([]))
>>> import attrs; attrs.evolve(pipeline, config=attrs.evolve(pipeline.config, seed=3)).config.seed
3
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import attrs

from crisp.backends.mujoco import MujocoSimulator
from crisp.backends.vlm import VLMClient
from crisp.behavior import Behavior
from crisp.ledger import Budget
from crisp.run import Run
from crisp.stages.analyzer import Analyzer
from crisp.stages.codegen import JointCodeGenerator
from crisp.stages.planner import Planner


@attrs.frozen
class PipelineConfig:
    """Settings of a run.

    Attributes:
        seed: seed for every random choice (a run with the same inputs, seed and cached
            replies reproduces its artifacts).
        budget: limits on calls / images / cost / wall time.
        size: (width, height) of every image and the video.
        fps: video frame rate.
        rate_hz: trajectory sample rate.
        keyframes_per_step: cap on turning-point keyframes per continuous step.
        physics: play with the robot's actuators (fixed-base robots) instead of kinematically.
        workers: rendering processes (None: the usable cores, at most 4).
        max_duration_s: longest plan accepted from the planner.
        model_morphology: ask the planner's model for a morphology summary.
    """

    seed: int = 0
    budget: Budget = attrs.field(factory=Budget)
    size: tuple[int, int] = (480, 360)
    fps: float = 30.0
    rate_hz: float = 60.0
    keyframes_per_step: int = 4
    physics: bool = False
    workers: int | None = None
    max_duration_s: float = 20.0
    model_morphology: bool = True


def default_simulator(robot, config: PipelineConfig) -> MujocoSimulator:
    return MujocoSimulator(robot, size=config.size, workers=config.workers)


@attrs.frozen
class Pipeline:
    """CRISP's stages as one frozen record; swap any with ``attrs.evolve``.

    Attributes:
        analyzer: profile, optional model-written morphology, visual dictionary.
        planner: scenario -> (Translation, Plan); any object or callable of that shape.
        codegen: (plan, profile, dictionary) -> MotionProgram.
        critic: the Motion Evaluator used by replanning (None: CRISP without replanning).
        config: seed, budgets, image size, playback options.
        simulator: ``(robot, config) -> Simulator``.
        labels: free-form facts recorded in run.json (e.g. ``{"scripted": True}``).
    """

    analyzer: Any
    planner: Any
    codegen: Any
    critic: Any = None
    config: PipelineConfig = attrs.field(factory=PipelineConfig)
    simulator: Callable[..., Any] = default_simulator
    labels: dict[str, Any] = attrs.field(factory=dict)

    @classmethod
    def from_client(cls, client: VLMClient, *, codegen_client: VLMClient | None = None,
                    config: PipelineConfig | None = None, cache_dir: Path | None = None,
                    **labels: Any) -> Pipeline:
        """The default stages over given clients (planner and codegen may differ)."""
        config = config or PipelineConfig()
        kwargs = {} if cache_dir is None else {"cache_dir": cache_dir}
        return cls(
            analyzer=Analyzer(client if config.model_morphology else None, **kwargs),
            planner=Planner(client, max_duration_s=config.max_duration_s),
            codegen=JointCodeGenerator(codegen_client or client),
            config=config, labels=dict(labels),
        )

    @classmethod
    def from_model(cls, model: str = "gpt-4o", *, api_base: str | None = None,
                   codegen_model: str | None = None, config: PipelineConfig | None = None,
                   cache_dir: Path | None = None, reply_cache: bool = True, refresh: bool = False,
                   **client_options: Any) -> Pipeline:
        """The paper's setup over LiteLLM: ``Pipeline.from_model("gpt-4o")`` (temperature 0).

        Args:
            model: any LiteLLM model name ("gpt-4o", "anthropic/claude-...",
                "ollama/llava", "openai/<name>" with ``api_base`` for vLLM/llama.cpp).
            api_base: URL of an OpenAI-compatible server.
            codegen_model: a different (vision) model for the Joint Code Generator.
            cache_dir: crisp's cache (default ``$CRISP_CACHE_DIR`` or ``~/.cache/crisp``).
            reply_cache: answer identical requests from ``<cache_dir>/replies`` (at
                temperature 0 a re-run then reproduces its artifacts at no cost).
            refresh: ask the model even when a reply is cached, and overwrite it.
            client_options: passed to :class:`~crisp.backends.litellm.LiteLLMClient`.
        """
        from crisp.backends.litellm import LiteLLMClient
        from crisp.stages.analyzer import default_cache_dir

        if reply_cache:
            client_options.setdefault("cache_dir", Path(cache_dir or default_cache_dir()) / "replies")
        client_options.setdefault("refresh", refresh)
        planner = LiteLLMClient(model, api_base=api_base, **client_options)
        codegen = (LiteLLMClient(codegen_model, api_base=api_base, **client_options)
                   if codegen_model else planner)
        return cls.from_client(planner, codegen_client=codegen, config=config,
                               cache_dir=cache_dir)

    def run(self, robot, scenario: str, out_dir: str | Path | None = None, *,
            progress: Callable[[str, int, int], None] | None = None) -> Behavior:
        """Generate a behaviour for ``robot`` in ``scenario``; artifacts go to ``out_dir``
        (default ``runs/<time>-<robot>``) as the run goes."""
        return Run.start(self, robot, scenario, out_dir, progress=progress).execute()

    def resume(self, run_dir: str | Path, *,
               progress: Callable[[str, int, int], None] | None = None) -> Behavior:
        """Continue a killed or failed run from its directory; finished stages are reused."""
        return Run.reopen(self, run_dir, progress=progress).execute()
