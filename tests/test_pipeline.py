"""The pipeline end to end (paper §III-A..C) with a scripted model and over real HTTP.

What is checked is what the paper says each stage receives: the planner gets the
morphology text, the candidate call sees all of J, the motion call sees the candidates'
D_visual images and only those. Plus the run directory, the ledger, resume, budgets,
replay, reproducibility and swapping a stage.
"""

from __future__ import annotations

import json
from pathlib import Path

import attrs
import pytest
from fake_openai import fake_server_fixture  # noqa: F401 (the fake_server fixture)
from pipeline_scripts import (
    CONFIG,
    SCENARIO,
    first_text,
    ledger_lines,
    requests_of,
    run_json,
    scripted,
    serve_demo,
    sha256_file,
    wire_images,
    wire_stage,
    wire_text,
)

from crisp import Behavior, Budget, Pipeline, Plan, Planner, ScriptedVLM, Step, Translation
from crisp.demo import SCRIPTS, demo_reply
from crisp.errors import BudgetExceeded, ModelOutputError
from crisp.visual_dictionary import VisualDictionary

RUN_FILES = ["profile.json", "plan.json", "translation.json", "program.json", "trajectory.csv",
             "video.mp4", "keyframes.png", "ledger.jsonl", "run.json"]


def pipeline(client, **kw) -> Pipeline:
    return Pipeline.from_client(client, config=kw.pop("config", CONFIG), **kw)


@pytest.fixture(scope="module")
def tabletop(tmp_path_factory):
    """One finished scripted run on the built-in robot, shared by the checks below."""
    client = scripted()
    run_dir = tmp_path_factory.mktemp("tabletop") / "run"
    behavior = pipeline(client, scripted=True).run("tabletop", SCENARIO, run_dir)
    return client, run_dir, behavior


# -- what each stage sends ------------------------------------------------------------------

def check_requests(history, run_dir: Path, robot: str) -> None:
    """The paper's inputs of every stage are in the requests the model received."""
    stages = [r.stage for r in history]
    n = len(SCRIPTS[robot]["steps"])
    assert stages == (["analyzer.morphology", "plan.translate", "plan.steps"]
                      + ["codegen.candidates", "codegen.motion"] * n)
    profile = json.loads((run_dir / "profile.json").read_text())
    morphology = profile["model_morphology"]
    assert morphology and morphology == json.loads(demo_reply(history[0]))["morphology"]
    # §III-B: the planner's two calls carry the robot's morphology
    for r in requests_of(history, "plan.translate") + requests_of(history, "plan.steps"):
        assert morphology in first_text(r) and not r.images
    # §III-C: the candidate call lists every joint of J (with its limits)
    joints = [j["name"] for j in profile["joints"]]
    assert joints
    for r in requests_of(history, "codegen.candidates"):
        text = first_text(r)
        assert all(f"- {name}: " in text for name in joints), "a joint of J is missing"
        assert not r.images
    # §III-C: the motion call carries the candidates' D_visual images, and only those
    dictionary = VisualDictionary.load(run_dir / "visual_dictionary" / "visual_dictionary.json")
    files = {e.joint: sha256_file(e.image) for e in dictionary.entries}
    assert len(set(files.values())) == len(files), "two joints share one image"
    for k, (cand, motion) in enumerate(zip(requests_of(history, "codegen.candidates"),
                                           requests_of(history, "codegen.motion"),
                                           strict=True), 1):
        names = json.loads(demo_reply(cand))["candidates"]
        assert names == SCRIPTS[robot]["steps"][k - 1][3]
        assert motion.image_hashes == [files[name] for name in names]
        assert len(motion.images) == len(names)
        assert f"Current step {k} " in first_text(motion)


def check_run_dir(run_dir: Path, history, robot: str) -> None:
    for name in RUN_FILES:
        assert (run_dir / name).is_file() and (run_dir / name).stat().st_size > 0, name
    assert sorted((run_dir / "keyframes").glob("*.png"))
    assert (run_dir / "visual_dictionary" / "visual_dictionary.json").is_file()
    record = run_json(run_dir)
    assert record["status"] == "complete" and record["stopped_at"] is None
    assert record["inputs"] == {"robot": robot, "scenario": SCENARIO}
    assert record["seed"] == CONFIG.seed
    assert {"python", "crisp", "mujoco", "numpy"} <= set(record["versions"])
    assert set(record["stage_seconds"]) >= {"analyzer", "planner", "codegen", "playback"}
    # ledger totals = what the model actually received
    sent = sum(len(r.images) for r in history)
    assert sent > 0
    assert record["totals"]["run"]["calls"] == len(history)
    assert record["totals"]["run"]["images"] == sent
    assert record["totals"]["stages"]["codegen.motion"]["images"] == sent
    assert sum(line["images"] for line in ledger_lines(run_dir)) == sent
    stored = {p.stem for p in (run_dir / "images").glob("*.png")}
    assert stored == {h for r in history for h in r.image_hashes}


def test_tabletop_requests_carry_what_the_paper_says(tabletop):
    client, run_dir, _ = tabletop
    check_requests(client.history, run_dir, "tabletop")


def test_tabletop_run_directory_is_complete(tabletop):
    client, run_dir, behavior = tabletop
    check_run_dir(run_dir, client.history, "tabletop")
    assert run_json(run_dir)["labels"] == {"scripted": True}
    assert behavior.totals["run"]["images"] == run_json(run_dir)["totals"]["run"]["images"]
    program = json.loads((run_dir / "program.json").read_text())
    assert len(program["steps"]) == len(SCRIPTS["tabletop"]["steps"])


def test_behavior_load_replays_a_finished_run(tabletop):
    _, run_dir, behavior = tabletop
    again = Behavior.load(run_dir)
    assert again.status == "complete"
    assert again.plan == behavior.plan and again.program == behavior.program
    assert again.trajectory.joint_names == behavior.trajectory.joint_names
    assert (again.trajectory.values == behavior.trajectory.values).all()
    assert len(again.visual_log.keyframes) == len(behavior.visual_log.keyframes)
    assert again.totals == behavior.totals
    html = again._repr_html_()
    assert "<video" in html and behavior.plan.steps[0].description in html


def test_same_inputs_seed_and_script_reproduce_the_artifacts(tabletop, tmp_path):
    _, first, _ = tabletop
    pipeline(scripted(), scripted=True).run("tabletop", SCENARIO, tmp_path / "again")
    for name in ("plan.json", "translation.json", "program.json", "trajectory.csv"):
        assert (tmp_path / "again" / name).read_bytes() == (first / name).read_bytes(), name


@pytest.mark.menagerie
def test_g1_end_to_end(tmp_path):
    client = scripted()
    run_dir = tmp_path / "g1"
    behavior = pipeline(client, config=attrs.evolve(CONFIG, fps=10)).run(
        "unitree_g1", SCENARIO, run_dir)  # fewer video frames: software rendering is slow
    check_requests(client.history, run_dir, "unitree_g1")
    check_run_dir(run_dir, client.history, "unitree_g1")
    assert len(behavior.profile.joints) >= 23  # the paper's G1: legs, waist, 7-DOF arms


# -- over HTTP ------------------------------------------------------------------------------

def test_end_to_end_over_http_with_litellm(fake_server, tmp_path, monkeypatch):
    monkeypatch.delenv("OPENAI_API_KEY", raising=False)
    serve_demo(fake_server)
    p = Pipeline.from_model("openai/fake", api_base=fake_server.url, config=CONFIG,
                            cache_dir=tmp_path / "cache", max_retries=0, timeout=30)
    run_dir = tmp_path / "run"
    p.run("tabletop", SCENARIO, run_dir)
    bodies = fake_server.requests
    stages = [wire_stage(b) for b in bodies]
    n = len(SCRIPTS["tabletop"]["steps"])
    assert stages == (["analyzer.morphology", "plan.translate", "plan.steps"]
                      + ["codegen.candidates", "codegen.motion"] * n)
    record = run_json(run_dir)
    assert record["status"] == "complete" and record["models"]["planner"] == "openai/fake"
    sent = [wire_images(b) for b in bodies]
    assert record["totals"]["run"]["calls"] == len(bodies)
    assert record["totals"]["run"]["images"] == sum(map(len, sent)) > 0
    assert record["totals"]["run"]["tokens_in"] == 11 * len(bodies)  # the fake's usage
    dictionary = VisualDictionary.load(run_dir / "visual_dictionary" / "visual_dictionary.json")
    files = {e.joint: sha256_file(e.image) for e in dictionary.entries}
    motions = [(b, h) for b, h, s in zip(bodies, sent, stages, strict=True)
               if s == "codegen.motion"]
    for k, (body, hashes) in enumerate(motions):
        assert hashes == [files[name] for name in SCRIPTS["tabletop"]["steps"][k][3]]
        assert f"Current step {k + 1} " in wire_text(body)
    assert all(not h for h, s in zip(sent, stages, strict=True) if s != "codegen.motion")


# -- failures, partial runs, resume ---------------------------------------------------------

def test_planner_exhaustion_leaves_a_consistent_partial_run(tmp_path):
    client = scripted({"plan.steps": {"always": {"steps": []}}})
    run_dir = tmp_path / "run"
    with pytest.raises(ModelOutputError, match="plan.steps") as err:
        pipeline(client).run("tabletop", SCENARIO, run_dir)
    assert err.value.stage == "plan.steps"
    record = run_json(run_dir)
    assert record["status"] == "failed" and record["stopped_at"] == "planner"
    assert "plan.steps" in record["error"]
    assert (run_dir / "profile.json").exists() and (run_dir / "ledger.jsonl").exists()
    for name in ("plan.json", "translation.json", "program.json", "trajectory.csv", "video.mp4"):
        assert not (run_dir / name).exists(), name
    assert record["totals"]["run"]["calls"] == len(client.history)


def test_codegen_failure_then_resume_continues_after_the_last_saved_step(tmp_path):
    # step 3's candidate call keeps naming a joint the robot does not have
    bad = scripted({"codegen.candidates": {3: {"candidates": ["left_wing"]},
                                           4: {"candidates": ["left_wing"]},
                                           5: {"candidates": ["left_wing"]}}})
    run_dir = tmp_path / "run"
    with pytest.raises(ModelOutputError, match="codegen.candidates"):
        pipeline(bad).run("tabletop", SCENARIO, run_dir)
    record = run_json(run_dir)
    assert record["status"] == "failed" and record["stopped_at"] == "codegen"
    assert "left_wing" in record["error"]
    for name in ("profile.json", "plan.json", "translation.json"):
        assert (run_dir / name).exists(), name
    assert sorted(p.name for p in (run_dir / "program_steps").iterdir()) == [
        "step_01.json", "step_02.json"]
    for name in ("program.json", "trajectory.csv", "video.mp4"):
        assert not (run_dir / name).exists(), name
    calls_before = record["totals"]["run"]["calls"]
    plan_before = (run_dir / "plan.json").read_bytes()

    good = ScriptedVLM(demo_reply, model=bad.model)  # same model: its morphology is cached
    behavior = pipeline(good).resume(run_dir)
    stages = [r.stage for r in good.history]
    assert not [s for s in stages if s.startswith("plan.")], "the planner was asked again"
    assert stages == ["codegen.candidates", "codegen.motion"] * 2
    assert [first_text(r).count("Current step 3 ") for r in good.history[:2]] == [1, 1]
    assert (run_dir / "plan.json").read_bytes() == plan_before
    record = run_json(run_dir)
    assert record["status"] == "complete" and record["stopped_at"] is None
    assert record["totals"]["run"]["calls"] == calls_before + len(good.history)
    assert len(behavior.program.steps) == 4 and (run_dir / "video.mp4").exists()
    # the resumed program keeps the two steps written before the failure
    first_two = json.loads((run_dir / "program_steps" / "step_02.json").read_text())["steps"]
    assert json.loads((run_dir / "program.json").read_text())["steps"][:2] == first_two


def test_resume_reuses_the_plan_even_with_a_planner_that_would_fail(tmp_path):
    run_dir = tmp_path / "run"
    client = scripted({"codegen.motion": {"always": "not json at all"}})
    with pytest.raises(ModelOutputError, match="codegen.motion"):
        pipeline(client).run("tabletop", SCENARIO, run_dir)
    assert run_json(run_dir)["stopped_at"] == "codegen"

    def planner_must_not_run(scenario, profile):
        raise AssertionError("plan.json exists; the planner must not be called")

    good = ScriptedVLM(demo_reply, model=client.model)
    p = attrs.evolve(pipeline(good), planner=planner_must_not_run)
    p.resume(run_dir)
    assert run_json(run_dir)["status"] == "complete"
    assert {r.stage for r in good.history} == {"codegen.candidates", "codegen.motion"}


def test_budget_max_calls_stops_the_run_and_says_where(tmp_path):
    config = attrs.evolve(CONFIG, budget=Budget(max_calls=4))
    client = scripted()
    run_dir = tmp_path / "run"
    with pytest.raises(BudgetExceeded, match="max_calls"):
        pipeline(client, config=config).run("tabletop", SCENARIO, run_dir)
    # calls 1-3: morphology, translate, steps; the 4th is codegen's first candidate call
    record = run_json(run_dir)
    assert record["status"] == "failed" and record["stopped_at"] == "codegen"
    assert "max_calls" in record["error"]
    assert record["totals"]["run"]["calls"] <= 4
    assert len(client.history) == record["totals"]["run"]["calls"]
    assert (run_dir / "plan.json").exists() and not (run_dir / "program.json").exists()


def test_budget_stops_in_the_planner(tmp_path):
    config = attrs.evolve(CONFIG, budget=Budget(max_calls=2))
    run_dir = tmp_path / "run"
    with pytest.raises(BudgetExceeded):
        pipeline(scripted(), config=config).run("tabletop", SCENARIO, run_dir)
    record = run_json(run_dir)
    assert record["stopped_at"] == "planner" and not (run_dir / "plan.json").exists()


# -- the public API and swapping a stage (docs/extending.md) --------------------------------

def my_planner(scenario, profile):
    """A planner without a model: the pattern docs/extending.md shows."""
    return (Translation(human_response="Wave back.",
                        robot_action="Turn toward the person and nod the head."),
            Plan("Turn toward the person and nod the head.",
                 (Step(1, "Turn the torso and head slightly toward the person", 0.0, 0.8),
                  Step(2, "Raise the left arm up beside the head", 0.8, 1.8))))


def test_a_plain_function_replaces_the_planner(tmp_path):
    from crisp import Pipeline as PublicPipeline

    assert PublicPipeline is Pipeline
    client = scripted()
    p = attrs.evolve(pipeline(client), planner=my_planner)
    behavior = p.run("tabletop", SCENARIO, tmp_path / "run")
    stages = [r.stage for r in client.history]
    assert "plan.translate" not in stages and "plan.steps" not in stages
    assert stages[1:] == ["codegen.candidates", "codegen.motion"] * 2
    assert behavior.plan == my_planner(SCENARIO, None)[1]
    assert json.loads((tmp_path / "run" / "translation.json").read_text()) == {
        "human_response": "Wave back.",
        "robot_action": "Turn toward the person and nod the head."}
    # codegen was asked about the replaced plan's action
    assert all("nod the head" in first_text(r) for r in client.history[1:])


def test_a_planner_subclass_replaces_one_step_of_it(tmp_path):
    @attrs.frozen
    class FixedTranslation(Planner):  # as docs/extending.md subclasses it
        max_duration_s: float = 8.0

        def translate(self, scenario, profile):
            return Translation("Wave back.", SCRIPTS["tabletop"]["translation"]["robot_action"])

    client = scripted()
    base = pipeline(client)
    p = attrs.evolve(base, planner=FixedTranslation(base.planner.client))
    p.run("tabletop", SCENARIO, tmp_path / "run")
    stages = [r.stage for r in client.history]
    assert "plan.translate" not in stages and stages.count("plan.steps") == 1
    assert run_json(tmp_path / "run")["status"] == "complete"
    assert "ends by 8 s" in first_text(next(r for r in client.history if r.stage == "plan.steps"))
    # the subclass was given the ledger's client like the default planner
    assert any(line["stage"] == "plan.steps" for line in ledger_lines(tmp_path / "run"))


# -- how a run ends, whatever stops it ------------------------------------------------------

def test_interrupt_is_recorded_and_the_run_resumes(tmp_path):
    # Ctrl-C during step 3's motion call
    client = scripted({"codegen.motion": {3: KeyboardInterruptReply()}})
    run_dir = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt):
        pipeline(client).run("tabletop", SCENARIO, run_dir)
    record = run_json(run_dir)
    assert record["status"] == "interrupted" and record["stopped_at"] == "codegen"
    assert len(list((run_dir / "program_steps").glob("step_*.json"))) == 2
    good = ScriptedVLM(demo_reply, model=client.model)
    pipeline(good).resume(run_dir)
    assert [r.stage for r in good.history] == ["codegen.candidates", "codegen.motion"] * 2
    assert run_json(run_dir)["status"] == "complete"


class KeyboardInterruptReply:
    """A scripted 'reply' that raises KeyboardInterrupt when the request arrives."""

    def __call__(self, request):
        raise KeyboardInterrupt


def test_a_custom_stage_raising_any_error_marks_the_run_failed(tmp_path):
    def broken_planner(scenario, profile):
        raise ZeroDivisionError("my planner divided by zero")

    run_dir = tmp_path / "run"
    with pytest.raises(ZeroDivisionError):
        attrs.evolve(pipeline(scripted()), planner=broken_planner).run(
            "tabletop", SCENARIO, run_dir)
    record = run_json(run_dir)
    assert record["status"] == "failed" and record["stopped_at"] == "planner"
    assert "ZeroDivisionError" in record["error"] and "divided by zero" in record["error"]


def test_an_unknown_robot_fails_at_load(tmp_path):
    from crisp.errors import CrispError

    run_dir = tmp_path / "run"
    with pytest.raises(CrispError, match="no_such_robot_xyz"):
        pipeline(scripted()).run("no_such_robot_xyz", SCENARIO, run_dir)
    record = run_json(run_dir)
    assert record["status"] == "failed" and record["stopped_at"] == "load"
    assert not (run_dir / "profile.json").exists()


def test_run_refuses_an_existing_run_and_an_empty_scenario(tabletop, tmp_path):
    from crisp.errors import ArtifactError, CrispError

    _, run_dir, _ = tabletop
    with pytest.raises(ArtifactError, match="already holds a run"):
        pipeline(scripted()).run("tabletop", SCENARIO, run_dir)
    with pytest.raises(CrispError, match="scenario is empty"):
        pipeline(scripted()).run("tabletop", "  ", tmp_path / "empty")
    assert not (tmp_path / "empty" / "run.json").exists()


def test_resuming_a_finished_run_asks_no_model(tabletop, tmp_path):
    import shutil

    _, run_dir, behavior = tabletop
    copy = tmp_path / "copy"
    shutil.copytree(run_dir, copy)
    client = scripted()
    again = pipeline(client).resume(copy)
    assert client.history == [] or [r.stage for r in client.history] == ["analyzer.morphology"]
    assert again.program == behavior.program
    assert run_json(copy)["status"] == "complete"
    assert run_json(copy)["totals"]["run"]["calls"] == (
        run_json(run_dir)["totals"]["run"]["calls"] + len(client.history))


def test_a_moved_run_directory_still_resumes_and_replays(tmp_path):
    import shutil

    client = scripted({"codegen.candidates": {"always": {"candidates": ["tail"]}}})
    first = tmp_path / "first"
    with pytest.raises(ModelOutputError):
        pipeline(client).run("tabletop", SCENARIO, first)
    moved = tmp_path / "moved"
    shutil.move(first, moved)
    good = ScriptedVLM(demo_reply, model=client.model)
    pipeline(good).resume(moved)
    motion = next(r for r in good.history if r.stage == "codegen.motion")
    joints = moved / "visual_dictionary" / "joints"
    assert motion.image_hashes == [sha256_file(joints / f"{n}.png")
                                   for n in SCRIPTS["tabletop"]["steps"][0][3]]
    assert run_json(moved)["status"] == "complete"
    shutil.move(moved, tmp_path / "again")
    replay = Behavior.load(tmp_path / "again")
    assert replay.status == "complete" and Path(replay.visual_log.strip).exists()
    assert all(Path(p).is_file() and "again" in p for p in replay.visual_log.image_paths)


def test_resume_keeps_the_runs_own_settings_but_takes_the_new_budget(tmp_path):
    run_dir = tmp_path / "run"
    small = attrs.evolve(CONFIG, size=(128, 96), fps=10.0, budget=Budget(max_calls=3))
    with pytest.raises(BudgetExceeded):
        pipeline(scripted(), config=small).run("tabletop", SCENARIO, run_dir)
    assert run_json(run_dir)["status"] == "failed"

    # resumed by a pipeline with default size and fps and no budget
    resumed = attrs.evolve(CONFIG, size=(320, 240), fps=30.0)
    behavior = pipeline(ScriptedVLM(demo_reply), config=resumed).resume(run_dir)
    from crisp.video import read_video

    frames = read_video(behavior.video)
    assert frames[0].shape[:2] == (96, 128)  # the run's own size, not the new pipeline's
    assert len(frames) == int(behavior.trajectory.duration * 10.0 + 1e-9) + 1
    assert run_json(run_dir)["status"] == "complete"
