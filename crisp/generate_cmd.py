"""`crisp generate` and `crisp demo`: behaviours end to end from the command line."""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

import attrs

from crisp.ledger import Budget


class StageProgress:
    """Prints one line per stage change and a bar for counted work."""

    def __init__(self) -> None:
        from crisp.cli import Progress

        self._bars: dict[str, Progress] = {}
        self._Progress = Progress

    def __call__(self, stage: str, done: int, total: int) -> None:
        if stage not in self._bars:
            self._bars[stage] = self._Progress(f"  {stage}")
        self._bars[stage](done, total)


def _print_result(behavior, scripted: bool) -> None:
    run = behavior.totals.get("run", {})
    cost = run.get("cost", 0.0)
    unknown = run.get("unknown_cost", 0)
    label = " (scripted model, no API calls)" if scripted else ""
    print(f"\n{behavior.profile.robot}: {behavior.plan.action}")
    for s in behavior.plan.steps:
        print(f"  step {s.index} ({s.start:g}-{s.end:g} s): {s.description}")
    print(f"video:     {behavior.video}")
    print(f"keyframes: {behavior.visual_log.strip}")
    print(f"totals{label}: {run.get('calls', 0)} calls, {run.get('images', 0)} images, "
          f"{run.get('tokens_in') or 0}+{run.get('tokens_out') or 0} tokens, cost "
          + (f"${cost:.4f}" if not unknown else f"${cost:.4f} + {unknown} calls of unknown cost")
          )
    try:
        seconds = json.loads((Path(behavior.run_dir) / "run.json").read_text())["stage_seconds"]
        print("time:      " + ", ".join(f"{k} {v:.1f} s" for k, v in seconds.items()))
    except (OSError, ValueError, KeyError):
        pass


def _config(args: argparse.Namespace):
    from crisp.pipeline import PipelineConfig

    budget = Budget(max_calls=getattr(args, "budget_calls", None),
                    max_images=getattr(args, "budget_images", None),
                    max_cost=getattr(args, "budget_cost", None))
    return PipelineConfig(seed=args.seed, budget=budget, size=args.size,
                          physics=getattr(args, "physics", False))


def _recorded_models(args: argparse.Namespace) -> dict:
    if not args.resume:
        return {}
    try:
        return json.loads((Path(args.resume) / "run.json").read_text())["models"]
    except (OSError, ValueError, KeyError):
        return {}


def _models_for(args: argparse.Namespace) -> tuple[str, str | None]:
    """(planner, codegen) models: the flags, else on --resume the run's own, else gpt-4o."""
    recorded = _recorded_models(args)
    planner = args.model or recorded.get("planner") or "gpt-4o"
    codegen = args.codegen_model or recorded.get("codegen")
    return planner, codegen if codegen and codegen != planner else None


def run_generate(args: argparse.Namespace) -> int:
    from crisp.pipeline import Pipeline

    model, codegen_model = _models_for(args)
    pipeline = Pipeline.from_model(model, api_base=args.api_base,
                                   codegen_model=codegen_model, config=_config(args),
                                   reply_cache=not args.no_cache, refresh=args.refresh)
    progress = StageProgress()
    if args.resume:
        behavior = pipeline.resume(args.resume, progress=progress)
    else:
        behavior = pipeline.run(args.robot, args.scenario, args.out, progress=progress)
    _print_result(behavior, scripted=False)
    print(f"run directory: {behavior.run_dir}")
    return 0


def run_demo(args: argparse.Namespace) -> int:
    from crisp.demo import SCENARIO, demo_client
    from crisp.pipeline import Pipeline

    out = Path(args.out or "crisp-out/demo")
    robots = ["tabletop"]
    root = os.environ.get("MENAGERIE_ROOT")
    if root and Path(root, "unitree_g1").is_dir():
        robots.append("unitree_g1")
    elif not args.robot:
        print("note: MENAGERIE_ROOT not set; the demo runs the built-in robot only")
    if args.robot:
        robots = [args.robot]
    print(f"crisp demo: scenario {SCENARIO!r}, answered by a SCRIPTED model (offline, no key)")
    config = attrs.evolve(_config(args), workers=args.workers)
    pipeline = Pipeline.from_client(demo_client(), config=config, scripted=True,
                                    note="crisp demo: replies come from crisp.demo, not a model")
    for name in robots:
        run_dir = out / name
        if (run_dir / "run.json").exists():
            import shutil

            shutil.rmtree(run_dir)
        print(f"\n[{name}]")
        behavior = pipeline.run(name, SCENARIO, run_dir, progress=StageProgress())
        _print_result(behavior, scripted=True)
    print(f"\nall artifacts under {out}/ (run.json, ledger.jsonl, plan.json, program.json, ...)")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    from crisp.cli import parse_size

    p = sub.add_parser("generate", help="generate a behaviour with a real model (LiteLLM)")
    p.add_argument("robot", nargs="?", help="menagerie name, built-in name, MJCF/URDF file")
    p.add_argument("scenario", nargs="?", help='the situation, e.g. "A person waves to greet you"')
    p.add_argument("--model", help="LiteLLM model name (default gpt-4o; on --resume, the run's own)")
    p.add_argument("--codegen-model", help="a different vision model for the joint code generator")
    p.add_argument("--api-base",
                   help="URL of an OpenAI-compatible server (vLLM, llama.cpp, Ollama)")
    p.add_argument("--out", help="run directory (default runs/<time>-<robot>-<scenario>)")
    p.add_argument("--resume", metavar="RUN_DIR", help="continue a killed or failed run")
    p.add_argument("--budget-calls", type=int, help="stop after this many model calls")
    p.add_argument("--budget-images", type=int, help="stop before sending more images than this")
    p.add_argument("--budget-cost", type=float, help="stop once this many US dollars are spent")
    p.add_argument("--no-cache", action="store_true", help="do not read or write the reply cache")
    p.add_argument("--refresh", action="store_true",
                   help="ask the model again even when a reply is cached (and update the cache)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--size", type=parse_size, default=(480, 360))
    p.add_argument("--physics", action="store_true", help="play with actuators (fixed base)")
    p.set_defaults(run=_checked_generate)

    p = sub.add_parser("demo", help="the whole pipeline offline with a scripted model")
    p.add_argument("--out", help="output folder (default crisp-out/demo)")
    p.add_argument("--robot", help="run one robot only (tabletop or unitree_g1)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--size", type=parse_size, default=(480, 360))
    p.add_argument("--workers", type=int, default=None, help="rendering processes")
    p.set_defaults(run=run_demo)


def _checked_generate(args: argparse.Namespace) -> int:
    from crisp.errors import CrispError

    if not args.resume and (not args.robot or not args.scenario):
        raise CrispError('generate needs ROBOT and "SCENARIO" (or --resume RUN_DIR)')
    return run_generate(args)
