"""Every paper robot x a few paper scenarios, each run with its own budget, one overall cap.

    python examples/batch.py                      # $CRISP_MODEL (default gpt-4o), 5 robots x 3 scenarios
    python examples/batch.py --robots unitree_g1 pal_tiago --max-cost 3
    python examples/batch.py --scripted           # offline: the scripted demo model on tabletop

Each run gets runs/batch/<robot>-<scenario>/. Running the script again resumes what did
not finish (killed, failed, or stopped by its budget) and reloads what did, so a batch can
be stopped with Ctrl-C and continued. Needs MENAGERIE_ROOT and, headless, MUJOCO_GL=egl.
"""

import argparse
import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

from crisp import Behavior, Budget, CrispError, Pipeline, PipelineConfig
from crisp.demo import SCENARIO as DEMO_SCENARIO
from crisp.demo import demo_client

ROBOTS = ["unitree_g1", "google_robot", "hello_robot_stretch_3", "pal_tiago", "open_duck_mini_v2"]
SCENARIOS = {  # paper §IV: a simple, an emotional and a command scenario
    "greet": "A person waves their hand to greet you.",
    "sigh": "A person sighs deeply in disappointment in front of you.",
    "command": "A person commands you to move your torso up and down and swing your arms.",
}


def main() -> None:
    parser = argparse.ArgumentParser(description="Generate behaviours for robots x scenarios.")
    parser.add_argument("--robots", nargs="+", help=f"default: {' '.join(ROBOTS)}")
    parser.add_argument("--scenarios", nargs="+", choices=sorted(SCENARIOS),
                        help="default: all")
    parser.add_argument("--calls-per-run", type=int, default=40, help="budget of each run")
    parser.add_argument("--cost-per-run", type=float, default=1.0, help="US$ budget of each run")
    parser.add_argument("--max-cost", type=float, default=10.0,
                        help="stop starting new runs once the batch has spent this much")
    parser.add_argument("--out", type=Path, default=Path("runs/batch"))
    parser.add_argument("--scripted", action="store_true",
                        help="offline: the scripted demo model (it only knows the greeting,"
                             " on tabletop and unitree_g1)")
    args = parser.parse_args()

    # 1. One pipeline for the whole batch; the budget applies to each run on its own.
    budget = Budget(max_calls=args.calls_per_run, max_cost=args.cost_per_run)
    config = PipelineConfig(budget=budget)
    if args.scripted:
        pipeline = Pipeline.from_client(demo_client(), config=config, scripted=True)
        robots = args.robots or ["tabletop"]
        scenarios = {"greet": DEMO_SCENARIO}
        out = args.out.with_name(args.out.name + "-scripted")
        print("SCRIPTED model: replies come from crisp.demo, not from a model")
    else:
        model = os.environ.get("CRISP_MODEL", "gpt-4o")
        pipeline = Pipeline.from_model(model, api_base=os.environ.get("CRISP_API_BASE"),
                                       config=config)
        robots = args.robots or ROBOTS
        scenarios = {k: SCENARIOS[k] for k in (args.scenarios or SCENARIOS)}
        out = args.out
        print(f"model {model}: {len(robots)} robots x {len(scenarios)} scenarios -> {out}/")

    # 2. The loop. A failed run is reported and the batch goes on.
    rows, spent = [], 0.0
    for robot in robots:
        for name, scenario in scenarios.items():
            run_dir = out / f"{robot}-{name}"
            if spent >= args.max_cost:
                rows.append((robot, name, "skipped: batch budget spent", "", ""))
                continue
            try:
                if (run_dir / "run.json").exists():
                    behavior = Behavior.load(run_dir)
                    if behavior.status != "complete":
                        behavior = pipeline.resume(run_dir)
                else:
                    behavior = pipeline.run(robot, scenario, run_dir)
            except CrispError as err:
                rows.append((robot, name, f"failed: {str(err)[:70]}", "", str(run_dir)))
                continue
            except KeyboardInterrupt:
                print(f"\ninterrupted; run again to resume {run_dir}")
                break
            totals = behavior.totals.get("run", {})
            spent += totals.get("cost", 0.0)
            rows.append((robot, name, behavior.plan.action[:60],
                         f"{totals.get('calls', 0)} calls, ${totals.get('cost', 0.0):.3f}",
                         str(behavior.video)))
        else:
            continue
        break

    # 3. A summary table.
    print()
    for robot, name, what, cost, where in rows:
        print(f"{robot:<22} {name:<8} {what:<62} {cost:<18} {where}")
    print(f"\nspent ${spent:.3f} (costs LiteLLM cannot price are not included)")


# Rendering runs in spawned processes that import this file again: keep the work in main().
if __name__ == "__main__":
    main()
