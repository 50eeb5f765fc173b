"""Behavior: the result of a run, loadable again from its run directory (replay)."""

from __future__ import annotations

import base64
import html
import json
from pathlib import Path
from typing import Any

import attrs

from crisp.critics.critic import Critique
from crisp.errors import ArtifactError
from crisp.motion import MotionProgram, Plan
from crisp.profile import RobotProfile
from crisp.trajectory import Trajectory
from crisp.visual_log import VisualLog


@attrs.frozen(eq=False)
class Behavior:
    """A generated behaviour and everything about how it was made.

    Attributes:
        run_dir: the run directory holding every artifact.
        profile: the robot's profile (with the model-written morphology if any).
        plan: the timed plan.
        program: the joint-level program that was played.
        trajectory: the sampled joint trajectory (export it with ``trajectory.to_csv``).
        visual_log: the keyframes the critic would see.
        video: path of ``video.mp4``.
        totals: ledger totals (calls, images, tokens, cost, time) per stage and per run.
        status: ``complete`` for a finished run.
        critique: the pipeline critic's verdict (``critique.json``), or None without a critic.
    """

    run_dir: Path
    profile: RobotProfile
    plan: Plan
    program: MotionProgram
    trajectory: Trajectory
    visual_log: VisualLog
    video: Path
    totals: dict[str, Any]
    status: str = "complete"
    critique: Critique | None = None

    @classmethod
    def load(cls, run_dir: str | Path) -> Behavior:
        """Replay a finished run from its directory, without any model or rendering."""
        run_dir = Path(run_dir)
        try:
            run = json.loads((run_dir / "run.json").read_text())
            return cls(
                run_dir=run_dir,
                profile=RobotProfile.from_json((run_dir / "profile.json").read_text()),
                plan=Plan.from_json((run_dir / "plan.json").read_text()),
                program=MotionProgram.load(run_dir / "program.json"),
                trajectory=Trajectory.from_json(run_dir / "trajectory.json"),
                visual_log=VisualLog.load(run_dir / "visual_log.json"),
                video=run_dir / "video.mp4",
                totals=run.get("totals", {}),
                status=run.get("status", "unknown"),
                critique=Critique.from_dict(json.loads((run_dir / "critique.json").read_text()))
                if (run_dir / "critique.json").exists() else None,
            )
        except FileNotFoundError as err:
            raise ArtifactError(
                f"run directory {str(run_dir)!r} is incomplete: {Path(err.filename).name} is"
                " missing; resume it with Pipeline.resume(run_dir) or `crisp generate --resume`"
            ) from None

    def summary(self) -> str:
        run = self.totals.get("run", {})
        return (f"{self.profile.robot}: {len(self.plan.steps)} steps, {self.plan.duration:.1f} s,"
                f" {len(self.visual_log.keyframes)} keyframes; {run.get('calls', 0)} model calls,"
                f" {run.get('images', 0)} images, {run.get('tokens_in', 0) or 0}+"
                f"{run.get('tokens_out', 0) or 0} tokens")

    def _repr_html_(self) -> str:
        parts = [f"<h4>{html.escape(self.summary())}</h4>",
                 f"<p><b>Action:</b> {html.escape(self.plan.action)}</p><ol>"]
        parts += [f"<li>{html.escape(s.description)} ({s.start:g}-{s.end:g} s)</li>"
                  for s in self.plan.steps]
        parts.append("</ol>")
        if self.video.exists():
            data = base64.b64encode(self.video.read_bytes()).decode()
            parts.append(f'<video controls loop width="480" src="data:video/mp4;base64,{data}">'
                         "</video>")
        strip = Path(self.visual_log.strip)
        if strip.exists():
            data = base64.b64encode(strip.read_bytes()).decode()
            parts.append(f'<br><img style="max-width:100%" src="data:image/png;base64,{data}">')
        return "\n".join(parts)
