"""One run of a pipeline: its directory, its run.json, and resuming it.

Every stage writes its output as soon as it has it (atomically); on resume, stages whose
output is on disk are not run again, and the ledger continues where it stopped.
"""

from __future__ import annotations

import json
import platform
import re
import time
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import attrs

from crisp.backends.recording import RecordingClient
from crisp.backends.render import RenderSettings
from crisp.behavior import Behavior
from crisp.critics.critic import Evaluation
from crisp.errors import ArtifactError, CrispError
from crisp.fileio import ensure_writable_dir, write_json_atomic
from crisp.ledger import Ledger
from crisp.motion import MotionProgram, Plan
from crisp.render_cmd import render_program
from crisp.robot import Robot
from crisp.stages.common import with_client


def _versions() -> dict[str, str]:
    from importlib import metadata

    out = {"python": platform.python_version()}
    for name in ("crisp", "mujoco", "litellm", "numpy"):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def _slug(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-")[:40] or "run"


def _model_of(stage: Any) -> str:
    client = getattr(stage, "client", None)
    return getattr(client, "model", "") if client is not None else ""


def _recorded_config(record: dict[str, Any], current):
    """The run's own settings (size, rates, seed...) with the caller's budget: a resumed run
    renders like its first part, and a raised budget lets it continue."""
    fields = dict(record.get("config") or {})
    fields.pop("budget", None)
    if "size" in fields:
        fields["size"] = tuple(fields["size"])
    names = {f.name for f in attrs.fields(type(current))}
    return attrs.evolve(current, **{k: v for k, v in fields.items() if k in names})


class Run:
    """Executes a pipeline into a run directory. Use :meth:`start` or :meth:`reopen`."""

    def __init__(self, pipeline, robot_source, scenario: str, run_dir: Path,
                 record: dict[str, Any], progress=None) -> None:
        self.pipeline = pipeline
        self.robot_source = robot_source
        self.scenario = scenario
        self.dir = run_dir
        self.record = record
        self.progress = progress
        self.ledger = Ledger(run_dir)

    @classmethod
    def start(cls, pipeline, robot, scenario: str, out_dir=None, progress=None) -> Run:
        if not isinstance(scenario, str) or not scenario.strip():
            raise CrispError("the scenario is empty; describe the situation, e.g. "
                             "\"A person waves their hand to greet you\"")
        name = robot.name if isinstance(robot, Robot) else Path(str(robot)).name
        if out_dir is None:
            stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
            out_dir = Path("runs") / f"{stamp}-{_slug(name)}-{_slug(scenario)[:24]}"
        run_dir = ensure_writable_dir(out_dir)
        if (run_dir / "run.json").exists():
            raise ArtifactError(
                f"{str(run_dir)!r} already holds a run; resume it or pick a new --out")
        source = str(robot.path) if isinstance(robot, Robot) and robot.path else str(robot)
        record = {
            "status": "running",
            "inputs": {"robot": source, "scenario": scenario.strip()},
            "models": {"planner": _model_of(pipeline.planner),
                       "codegen": _model_of(pipeline.codegen),
                       "analyzer": _model_of(pipeline.analyzer)},
            "labels": pipeline.labels,
            "seed": pipeline.config.seed,
            "config": attrs.asdict(pipeline.config),
            "versions": _versions(),
            "started": datetime.now(UTC).isoformat(timespec="seconds"),
            "stage_seconds": {},
            "stopped_at": None,
        }
        run = cls(pipeline, robot, scenario.strip(), run_dir, record, progress)
        run.save()
        return run

    @classmethod
    def reopen(cls, pipeline, run_dir, progress=None) -> Run:
        run_dir = Path(run_dir)
        try:
            record = json.loads((run_dir / "run.json").read_text())
        except (OSError, ValueError) as err:
            raise ArtifactError(
                f"{str(run_dir)!r} is not a run directory (run.json: {err})") from None
        record["status"] = "running"
        record["stopped_at"] = None
        pipeline = attrs.evolve(pipeline, config=_recorded_config(record, pipeline.config))
        run = cls(pipeline, record["inputs"]["robot"], record["inputs"]["scenario"], run_dir,
                  record, progress)
        run.save()
        return run

    def save(self) -> None:
        self.record["totals"] = self.ledger.totals().to_dict()
        write_json_atomic(self.dir / "run.json", self.record)

    def _tick(self, stage: str):
        def report(done: int, total: int) -> None:
            if self.progress:
                self.progress(stage, done, total)
        return report

    def _client_wrapped(self, stage: Any) -> Any:
        client = getattr(stage, "client", None)
        if client is None or isinstance(client, RecordingClient):
            return stage
        return with_client(stage, RecordingClient(client, self.ledger, self.pipeline.config.budget))

    def _timed(self, name: str, fn, *args, **kwargs):
        self.record["stage"] = name
        self.save()
        t0 = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            spent = self.record["stage_seconds"].get(name, 0.0) + time.perf_counter() - t0
            self.record["stage_seconds"][name] = round(spent, 3)

    def execute(self) -> Behavior:
        try:
            behavior = self._execute()
        except (Exception, KeyboardInterrupt) as err:  # record where any failure stopped it
            interrupted = isinstance(err, KeyboardInterrupt)
            self.record["status"] = "interrupted" if interrupted else "failed"
            self.record["stopped_at"] = self.record.get("stage")
            message = str(err) if isinstance(err, CrispError) else f"{type(err).__name__}: {err}"
            self.record["error"] = message or type(err).__name__
            self.save()
            raise
        self.record["status"] = "complete"
        self.record["finished"] = datetime.now(UTC).isoformat(timespec="seconds")
        self.record.pop("stage", None)
        self.save()
        return attrs.evolve(behavior, totals=self.record["totals"])

    def _execute(self) -> Behavior:
        p = self.pipeline
        robot = self._timed("load", Robot.load, self.robot_source)
        sim = p.simulator(robot, p.config)
        try:
            return self._stages(robot, sim)
        finally:
            sim.close()

    def _stages(self, robot, sim) -> Behavior:
        p, d = self.pipeline, self.dir
        analyzer = self._client_wrapped(p.analyzer)
        presets = getattr(sim, "presets", {})
        settings = presets.get("critic") or RenderSettings.preset("critic", *p.config.size)
        profile, dictionary = self._timed(
            "analyzer", analyzer, robot, d / "visual_dictionary", settings,
            getattr(sim, "pool", None), self._tick("visual dictionary"))
        write_json_atomic(d / "profile.json", profile.to_dict())
        robot = attrs.evolve(robot, profile=profile)

        if (d / "plan.json").exists() and (d / "translation.json").exists():
            plan = Plan.from_json((d / "plan.json").read_text())
        else:
            planner = self._client_wrapped(p.planner)
            translation, plan = self._timed("planner", planner, self.scenario, profile)
            write_json_atomic(d / "translation.json", attrs.asdict(translation))
            write_json_atomic(d / "plan.json", plan.to_dict())
        self._tick("planner")(1, 1)

        if (d / "program.json").exists():
            program = MotionProgram.load(d / "program.json")
        else:
            steps_dir = d / "program_steps"
            partial = sorted(steps_dir.glob("step_*.json")) if steps_dir.exists() else []
            done = MotionProgram.load(partial[-1]) if partial else None
            tick = self._tick("codegen")

            def on_step(k: int, part: MotionProgram) -> None:
                part.save(steps_dir / f"step_{k:02d}.json")
                tick(k, len(plan.steps))

            codegen = self._client_wrapped(p.codegen)
            program = self._timed("codegen", codegen, plan, profile, dictionary, done=done,
                                  on_step=on_step)
            program.save(d / "program.json")

        result = self._timed(
            "playback", render_program, robot, program, d, physics=p.config.physics,
            fps=p.config.fps, rate_hz=p.config.rate_hz, max_per_step=p.config.keyframes_per_step,
            simulator=sim, progress=lambda label: self._tick(label))
        critique = None
        if p.critic is not None:
            evaluation = Evaluation(self.scenario, profile, plan, result.program,
                                    result.trajectory, result.visual_log, result.safety)
            critic = self._client_wrapped(p.critic)
            critique = self._timed("evaluator", critic, evaluation)
            write_json_atomic(d / "critique.json", critique.to_dict())
        return Behavior(run_dir=d, profile=profile, plan=plan, program=result.program,
                        trajectory=result.trajectory, visual_log=result.visual_log,
                        video=result.video, totals={}, critique=critique)


__all__ = ["Run"]
