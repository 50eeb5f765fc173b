"""The stages one at a time: each recovers from one bad reply by re-asking with the specific
error, and gives up with a ModelOutputError naming the stage when the replies stay bad."""

from __future__ import annotations

import json

import pytest
from pipeline_scripts import (
    CONFIG,
    SCENARIO,
    first_text,
    good_reply,
    scripted,
    sha256_file,
    with_fields,
)

from crisp import Analyzer, JointCodeGenerator, Plan, Planner, Robot, Step
from crisp.backends.render import RenderSettings
from crisp.demo import SCRIPTS
from crisp.errors import ModelOutputError

TABLETOP = SCRIPTS["tabletop"]


@pytest.fixture(scope="module")
def robot():
    return Robot.load("tabletop")


@pytest.fixture(scope="module")
def profile(robot):
    return robot.profile


@pytest.fixture(scope="module")
def dictionary(robot, tmp_path_factory):
    settings = RenderSettings.preset("critic", *CONFIG.size)
    _, d = Analyzer(None)(robot, tmp_path_factory.mktemp("vd"), settings)
    return d


@pytest.fixture(scope="module")
def plan():
    steps = tuple(Step(i, s[0], s[1], s[2]) for i, s in enumerate(TABLETOP["steps"], 1))
    return Plan(TABLETOP["translation"]["robot_action"], steps)


def reask_of(client, stage: str, n: int = 1) -> str:
    """The last user message of the n-th re-ask of ``stage`` (the quoted problem)."""
    reasks = [r for r in client.history if r.stage == stage and len(r.messages) > 1]
    request = reasks[n - 1]
    assert request.messages[-2].role == "assistant"  # the bad reply is quoted back
    assert request.messages[-1].role == "user"
    return request.messages[-1].text


def stage_calls(client, stage: str) -> int:
    return sum(r.stage == stage for r in client.history)


# -- analyzer -------------------------------------------------------------------------------

@pytest.mark.parametrize("bad, problem", [
    ('{"morphology": "Each arm has', "not JSON"),
    ({"morphology": "hi"}, "'hi' is too short"),
    ({"summary": "Each arm has four joints and the head pans and tilts."},
     "'morphology' is a required property"),
], ids=["malformed", "schema", "missing-field"])
def test_analyzer_recovers_from_one_bad_reply(profile, bad, problem):
    client = scripted({"analyzer.morphology": {1: bad}})
    out = Analyzer(client, cache_dir=None).morphology(profile)
    assert problem in reask_of(client, "analyzer.morphology")
    assert stage_calls(client, "analyzer.morphology") == 2
    assert "cannot smile" in out.model_morphology
    assert out.summary == out.model_morphology


def test_analyzer_without_a_model_keeps_the_deterministic_summary(profile):
    assert Analyzer(None, cache_dir=None).morphology(profile) == profile


def test_analyzer_caches_the_summary_per_model(profile, tmp_path):
    client = scripted()
    first = Analyzer(client, cache_dir=tmp_path).morphology(profile)
    again = Analyzer(client, cache_dir=tmp_path).morphology(profile)
    assert again == first and len(client.history) == 1
    other = scripted()  # another model is asked again
    Analyzer(other, cache_dir=tmp_path).morphology(profile)
    assert len(other.history) == 1


def test_analyzer_request_carries_the_joint_facts(profile):
    client = scripted()
    Analyzer(client, cache_dir=None).morphology(profile)
    text = first_text(client.history[0])
    assert profile.morphology in text
    assert all(name in text for name in profile.joint_names)


# -- planner --------------------------------------------------------------------------------

def steps_reply(*spans):
    return {"steps": [{"step": i, "description": f"move part {i}", "start": s, "end": e}
                      for i, (s, e) in enumerate(spans, 1)]}


@pytest.mark.parametrize("stage, bad, problem", [
    ("plan.translate", '{"human_response": "wave", ', "not JSON"),
    ("plan.translate", {"human_response": "wave"}, "'robot_action' is a required property"),
    ("plan.translate", {"human_response": "wave", "robot_action": ""}, "should be non-empty"),
    ("plan.steps", "Sure! Here are the steps: step 1 wave.", "not JSON"),
    ("plan.steps", {"steps": []}, "[] should be non-empty"),
    ("plan.steps", steps_reply((0, 2), (1, 3)), "steps must not overlap"),
    ("plan.steps", {"steps": [{"step": 1, "description": "wave", "start": "zero", "end": 2}]},
     "'zero' is not of type 'number'"),
    ("plan.steps", {"steps": [{"step": 1, "start": 0, "end": 2}]},
     "'description' is a required property"),
    ("plan.steps", steps_reply((0, 0.1)), "each step needs at least 0.3 s"),
    ("plan.steps", steps_reply((0, 10), (10, 30)), "keep it within 20"),
    ("plan.steps", {"steps": [{"step": 2, "description": "a", "start": 0, "end": 1}]},
     "numbered 1..1 in order"),
    ("plan.steps", steps_reply((0, 2), (3, 1)), "step 2 ends (1.0 s) before it starts (3.0 s)"),
], ids=["translate-malformed", "translate-missing", "translate-empty", "steps-malformed",
        "empty-plan", "overlap", "wrong-type", "no-description", "too-short", "too-long",
        "numbering", "backwards"])
def test_planner_recovers_from_one_bad_reply(profile, stage, bad, problem):
    client = scripted({stage: {1: bad}})
    translation, plan = Planner(client).plan(SCENARIO, profile)
    assert problem in reask_of(client, stage)
    assert stage_calls(client, stage) == 2
    assert translation.robot_action == TABLETOP["translation"]["robot_action"]
    assert [s.description for s in plan.steps] == [s[0] for s in TABLETOP["steps"]]
    assert plan.action == translation.robot_action


def test_planner_requests_carry_scenario_morphology_and_translation(profile):
    client = scripted()
    Planner(client).plan(SCENARIO, profile)
    translate, steps = client.history
    assert (translate.stage, steps.stage) == ("plan.translate", "plan.steps")
    for r in (translate, steps):
        assert SCENARIO in first_text(r) and profile.summary in first_text(r)
    for group, names in profile.groups.items():  # the joints by body part
        assert f"- {group}: {', '.join(names)}" in first_text(translate)
    assert TABLETOP["translation"]["robot_action"] in first_text(steps)
    assert "ends by 20 s" in first_text(steps)


@pytest.mark.parametrize("stage", ["plan.translate", "plan.steps"])
def test_planner_exhaustion_names_the_stage(profile, stage):
    client = scripted({stage: {"always": "no JSON here"}})
    with pytest.raises(ModelOutputError, match=f"stage '{stage}'") as err:
        Planner(client).plan(SCENARIO, profile)
    assert err.value.stage == stage and err.value.raw == "no JSON here"
    assert stage_calls(client, stage) == 3  # the ask and max_reasks=2 re-asks


def test_planner_exhaustion_on_record_errors_quotes_the_last_problem(profile):
    client = scripted({"plan.steps": {"always": steps_reply((0, 2), (1, 3))}})
    with pytest.raises(ModelOutputError, match="plan.steps.*must not overlap") as err:
        Planner(client, max_reasks=1).plan(SCENARIO, profile)
    assert err.value.stage == "plan.steps"
    assert stage_calls(client, "plan.steps") == 2


# -- codegen --------------------------------------------------------------------------------

def unknown_candidate(request):
    return with_fields(candidates=["left_sholder_pitch", "tail"])(request)


@pytest.mark.parametrize("stage, bad, problems", [
    ("codegen.candidates", "```json\n{\"candidates\": [\n```", ["not JSON"]),
    ("codegen.candidates", {"candidates": []}, ["[] should be non-empty"]),
    ("codegen.candidates", {"candidates": "torso_yaw"}, ["'torso_yaw' is not of type 'array'"]),
    ("codegen.candidates", unknown_candidate,
     ["unknown joints 'left_sholder_pitch' (did you mean left_shoulder_pitch", "'tail'"]),
    ("codegen.motion", "I would move the torso.", ["not JSON"]),
    ("codegen.motion", with_fields(targets={}, oscillations=[]),
     ["step 1 commands no joint", "torso_yaw, head_pan, head_tilt"]),
    ("codegen.motion", with_fields(targets={"torso_yaw": "a little"}),
     ["'a little' is not of type 'number'"]),
    ("codegen.motion", with_fields(targets={"left_wrist": 0.2}),
     ["'left_wrist' was unexpected", "not one of ['torso_yaw', 'head_pan', 'head_tilt']"]),
    ("codegen.motion", with_fields(step=3), ["this reply is for step 1, not step 3"]),
    ("codegen.motion", with_fields(oscillations=[{"joint": "torso_yaw", "amplitude": 0.2}]),
     ["give exactly one of 'cycles' or 'frequency_hz' (got neither)"]),
    ("codegen.motion", with_fields(oscillations=[{"joint": "torso_yaw", "amplitude": 0.2,
                                                  "cycles": 2, "frequency_hz": 1.0}]),
     ["(got both)"]),
], ids=["cand-malformed", "cand-empty", "cand-type", "cand-unknown", "motion-malformed",
        "no-joints", "wrong-type", "not-a-candidate", "wrong-step", "osc-neither", "osc-both"])
def test_codegen_recovers_from_one_bad_reply(profile, dictionary, plan, stage, bad, problems):
    client = scripted({stage: {1: bad}})
    program = JointCodeGenerator(client).generate(plan, profile, dictionary)
    text = reask_of(client, stage)
    for problem in problems:
        assert problem in text
    assert stage_calls(client, stage) == len(plan.steps) + 1
    assert len(program.steps) == len(plan.steps)
    assert dict(program.steps[0].targets) == TABLETOP["steps"][0][4]


def test_unknown_joint_reask_names_every_valid_joint(profile, dictionary, plan):
    client = scripted({"codegen.candidates": {1: {"candidates": ["neck"]}}})
    JointCodeGenerator(client).generate(plan, profile, dictionary)
    text = reask_of(client, "codegen.candidates")
    assert "'neck'" in text and "valid joint names:" in text
    assert all(name in text.split("valid joint names:")[1] for name in profile.joint_names)


def test_motion_images_follow_the_candidates_actually_chosen(profile, dictionary, plan):
    """Whatever joints the model names, the motion call carries exactly their images."""
    chosen = ["right_wrist", "torso_yaw"]
    client = scripted({"codegen.candidates": {1: {"candidates": chosen + ["torso_yaw"]}},
                       "codegen.motion": {1: {"step": 1, "targets": {"torso_yaw": 0.2},
                                              "oscillations": []}}})
    program = JointCodeGenerator(client).generate(plan, profile, dictionary)
    motion = next(r for r in client.history if r.stage == "codegen.motion")
    files = {e.joint: e.image for e in dictionary.entries}
    assert motion.image_hashes == [sha256_file(files[n]) for n in chosen]  # duplicates dropped
    assert all(f"- image {i}: {n} " in first_text(motion) for i, n in enumerate(chosen, 1))
    assert dict(program.steps[0].targets) == {"torso_yaw": 0.2}


def test_out_of_range_values_are_clipped_not_reasked(profile, dictionary, plan):
    joint = profile.joint("torso_yaw")
    client = scripted({"codegen.motion": {1: with_fields(targets={"torso_yaw": joint.upper + 5})}})
    program = JointCodeGenerator(client).generate(plan, profile, dictionary)
    assert stage_calls(client, "codegen.motion") == len(plan.steps)
    assert program.steps[0].targets["torso_yaw"] == pytest.approx(joint.upper)


def test_codegen_resumes_after_the_saved_steps(profile, dictionary, plan):
    first = scripted()
    seen = []
    full = JointCodeGenerator(first).generate(plan, profile, dictionary,
                                              on_step=lambda k, p: seen.append((k, p)))
    assert [k for k, _ in seen] == [1, 2, 3, 4]
    assert [len(p.steps) for _, p in seen] == [1, 2, 3, 4]
    later = scripted()
    resumed = JointCodeGenerator(later).generate(plan, profile, dictionary, done=seen[1][1])
    assert [first_text(r).split("Current step ")[1][0] for r in later.history] == [
        "3", "3", "4", "4"]
    assert resumed == full
    # the motion call of step 3 starts from the pose step 2 left
    motion3 = later.history[1]
    assert "left_shoulder_pitch: -2.6" in first_text(motion3)


@pytest.mark.parametrize("stage", ["codegen.candidates", "codegen.motion"])
def test_codegen_exhaustion_names_the_stage(profile, dictionary, plan, stage):
    client = scripted({stage: {"always": {"candidates": ["tail"], "targets": {}}}})
    with pytest.raises(ModelOutputError, match=f"stage '{stage}'") as err:
        JointCodeGenerator(client).generate(plan, profile, dictionary)
    assert err.value.stage == stage
    assert stage_calls(client, stage) == 3
    assert json.loads(err.value.raw)


def test_good_reply_helper_matches_the_demo(profile):
    client = scripted()
    Planner(client).plan(SCENARIO, profile)
    assert good_reply(client.history[0]) == TABLETOP["translation"]


def test_the_visual_dictionary_cache_is_not_reused_after_the_robot_file_changes(tmp_path):
    import shutil

    from crisp import Robot
    from crisp.backends.render import RenderSettings
    from crisp.robot import builtin_path
    from crisp.stages.analyzer import Analyzer

    mjcf = tmp_path / "bot.xml"
    shutil.copyfile(builtin_path("tabletop"), mjcf)
    analyzer = Analyzer(cache_dir=tmp_path / "cache")
    settings = RenderSettings.preset("video", 64, 48)
    analyzer.visual_dictionary(Robot.load(mjcf), tmp_path / "a", settings)
    analyzer.visual_dictionary(Robot.load(mjcf), tmp_path / "b", settings)
    assert len(list((tmp_path / "cache" / "visual_dictionary").iterdir())) == 1  # reused

    mjcf.write_text(mjcf.read_text().replace('rgba="0.95 0.60 0.25 1"', 'rgba="0.1 0.8 0.2 1"'))
    analyzer.visual_dictionary(Robot.load(mjcf), tmp_path / "c", settings)
    assert len(list((tmp_path / "cache" / "visual_dictionary").iterdir())) == 2  # rebuilt
