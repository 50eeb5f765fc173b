"""Plans and motion programs: records, validation against a profile, JSON, schema."""

from __future__ import annotations

import json
import math
import os

import attrs
import jsonschema
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from strategies import G1, PROFILES, SMALL, plans, programs

from crisp.errors import ProgramError
from crisp.motion import (
    Clip,
    MotionProgram,
    Oscillation,
    Plan,
    Step,
    StepMotion,
)
from crisp.schema import step_motion_schema

FAST = settings(max_examples=40, deadline=None)


def sm(k, start, end, targets=None, oscs=()):
    return StepMotion(k, start, end, targets or {}, oscs)


# --- Plan ---------------------------------------------------------------------------

@FAST
@given(plans())
def test_plan_json_round_trip(plan):
    again = Plan.from_json(plan.to_json())
    assert again == plan
    assert again.duration == plan.steps[-1].end


@pytest.mark.parametrize(
    "steps, message",
    [
        ([(1, 0, 1), (2, 1, 2), (3, 2.0, 1.0)], "step 3 ends (1.0 s) before it starts (2.0 s)"),
        ([(1, 0, 1), (2, 0.5, 2)], "step 2 starts at 0.5 s, before step 1 ends at 1.0 s"),
        ([(1, 0, 1), (3, 1, 2)], "the step at position 2 is numbered 3"),
        ([(2, 0, 1), (1, 1, 2)], "the step at position 1 is numbered 2"),
        ([(1, 1.0, 1.0)], "step 1 has no duration"),
        ([(1, -0.5, 1.0)], "step 1 starts at -0.5 s"),
        ([], "plan has no steps"),
    ],
)
def test_plan_rejects_bad_timelines_with_the_reason(steps, message):
    data = {"action": "wave", "steps": [
        {"step": k, "description": f"s{k}", "start": a, "end": b} for k, a, b in steps]}
    with pytest.raises(ProgramError) as e:
        Plan.from_dict(data)
    assert message in str(e.value)


def test_plan_allows_gaps_and_requires_text():
    plan = Plan("wave", (Step(1, "raise", 0, 1), Step(2, "wave", 2.5, 3)))
    assert plan.duration == 3.0
    with pytest.raises(ProgramError, match="description must be non-empty"):
        Step(1, "  ", 0, 1)
    with pytest.raises(ProgramError, match="action must be non-empty"):
        Plan("", (Step(1, "raise", 0, 1),))
    with pytest.raises(ProgramError, match="start time .* must be a number, got '0'"):
        Step(1, "raise", "0", 1)


# --- records --------------------------------------------------------------------------

def test_step_motion_is_frozen_and_hashable():
    m = StepMotion(1, 0, 1, {"head_yaw": 0.5})
    assert hash(m) == hash(StepMotion(1, 0.0, 1.0, {"head_yaw": 0.5}))
    with pytest.raises(TypeError):
        m.targets["head_yaw"] = 1.0  # type: ignore[index]
    with pytest.raises(attrs.exceptions.FrozenInstanceError):
        m.start = 2.0  # type: ignore[misc]


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), "0.5", None, True, [1]])
def test_non_number_targets_name_step_and_joint(bad):
    data = {"step": 2, "start": 0, "end": 1, "targets": {"head_yaw": bad}}
    with pytest.raises(ProgramError, match=r"step 2: target for 'head_yaw' must be a"):
        StepMotion.from_dict(data)


def test_nan_in_program_json_is_rejected():
    text = '{"steps": [{"step": 1, "start": 0, "end": 1, "targets": {"head_yaw": NaN}}]}'
    with pytest.raises(ProgramError, match="step 1: target for 'head_yaw' must be a finite"):
        MotionProgram.from_json(text)


@pytest.mark.parametrize(
    "osc, message",
    [
        ({"joint": "a", "amplitude": 0.3},
         "exactly one of 'cycles' or 'frequency_hz' (got neither)"),
        ({"joint": "a", "amplitude": 0.3, "cycles": 2, "frequency_hz": 1},
         "exactly one of 'cycles' or 'frequency_hz' (got both)"),
        ({"joint": "a", "amplitude": 0, "cycles": 2}, "amplitude must be > 0, got 0.0"),
        ({"joint": "a", "amplitude": 0.2, "cycles": -1}, "cycles must be > 0"),
        ({"joint": "a", "amplitude": 0.2, "cycle": 2}, "did you mean 'cycles'"),
        ({"joint": 3, "amplitude": 0.2, "cycles": 2}, "joint must be a joint name"),
    ],
)
def test_bad_oscillations_are_rejected_with_step(osc, message):
    with pytest.raises(ProgramError) as e:
        StepMotion.from_dict({"step": 4, "start": 0, "end": 1, "oscillations": [osc]})
    assert message in str(e.value) and str(e.value).startswith("step 4: ")


def test_duplicate_oscillation_joint_rejected():
    o = Oscillation("head_yaw", 0.1, cycles=1)
    with pytest.raises(ProgramError, match="'head_yaw' has two oscillations"):
        StepMotion(1, 0, 1, {}, (o, o))


def test_half_cycles_rounding():
    assert Oscillation("a", 0.1, cycles=3).half_cycles(2.0) == 6
    assert Oscillation("a", 0.1, cycles=0.2).half_cycles(2.0) == 1
    assert Oscillation("a", 0.1, frequency_hz=1.2).half_cycles(1.0) == 2
    assert Oscillation("a", 0.1, frequency_hz=1.3).half_cycles(1.0) == 3
    assert Oscillation("a", 0.1, frequency_hz=1.5).frequency(2.0) == 1.5


# --- program timeline, JSON ------------------------------------------------------------

def test_empty_program():
    with pytest.raises(ProgramError, match="^program has no steps$"):
        MotionProgram(())
    with pytest.raises(ProgramError, match="program has no steps"):
        MotionProgram.from_dict({"steps": []})


def test_program_rejects_overlap_and_order():
    with pytest.raises(ProgramError, match="step 2 starts at 0.5 s, before step 1 ends at 1.0 s"):
        MotionProgram((sm(1, 0, 1), sm(2, 0.5, 2)))
    with pytest.raises(ProgramError, match="position 1 is numbered 2"):
        MotionProgram((sm(2, 0, 1), sm(1, 1, 2)))
    assert MotionProgram((sm(1, 0, 1), sm(2, 1.5, 2))).duration == 2.0


@FAST
@given(st.sampled_from(PROFILES).flatmap(programs))
def test_program_json_round_trip(program):
    assert MotionProgram.from_json(program.to_json()) == program
    validated = program.validate(G1 if program.robot == "unitree_g1" else SMALL)
    assert MotionProgram.from_json(validated.to_json()) == validated


def test_save_load_is_atomic_and_round_trips(tmp_path):
    program = MotionProgram((sm(1, 0, 1, {"head_yaw": 0.5}),), robot="tiny", action="nod")
    path = tmp_path / "p.json"
    program.save(path)
    program.save(path)
    assert MotionProgram.load(path) == program
    assert os.listdir(tmp_path) == ["p.json"]


def test_readme_format_loads(tmp_path):
    doc = {"robot": "unitree_g1", "action": "wave", "steps": [
        {"step": 1, "description": "raise arm", "start": 0.0, "end": 1.0,
         "targets": {"left_shoulder_pitch_joint": -1.2},
         "oscillations": [{"joint": "left_wrist_yaw_joint", "amplitude": 0.4, "cycles": 3}]}]}
    path = tmp_path / "wave.json"
    path.write_text(json.dumps(doc))
    program = MotionProgram.load(path)
    assert program.step(1).targets == {"left_shoulder_pitch_joint": -1.2}
    assert program.step(1).oscillations[0].cycles == 3.0
    assert program.to_dict()["steps"][0] == doc["steps"][0]


def test_load_errors_name_the_file_line_and_column(tmp_path):
    path = tmp_path / "bad.json"
    path.write_text('{"steps": [\n  {"step": 1,, "start": 0}]}')
    with pytest.raises(ProgramError, match=r"bad.json: invalid JSON at line 2, column 14"):
        MotionProgram.load(path)
    path.write_text('{"steps": [{"step": 1, "start": 0, "end": 1, "targets": {"a": 1, "a": 2}}]}')
    with pytest.raises(ProgramError, match=r"bad.json: key 'a' appears twice"):
        MotionProgram.load(path)
    path.write_text('{"steps": [{"step": 1, "start": 0, "end": 1}], "robots": "x"}')
    with pytest.raises(ProgramError, match=r"bad.json: program has unknown field 'robots'"):
        MotionProgram.load(path)
    with pytest.raises(ProgramError, match=r"missing.json: cannot read it"):
        MotionProgram.load(tmp_path / "missing.json")


# --- validate against a profile ---------------------------------------------------------

def test_unknown_joint_names_step_close_match_and_known_joints():
    program = MotionProgram((sm(1, 0, 1), sm(2, 1, 2, {"left_elbw": 1.0})))
    with pytest.raises(ProgramError) as e:
        program.validate(SMALL)
    msg = str(e.value)
    assert "step 2: unknown joint 'left_elbw' (did you mean 'left_elbow'" in msg
    assert "known joints: " + ", ".join(SMALL.joint_names) in msg


def test_follower_and_uncommandable_explain_what_to_do():
    program = MotionProgram((
        sm(1, 0, 1, {"left_finger_mimic": 0.2}),
        sm(2, 1, 2, {}, (Oscillation("camera_mount", 0.1, cycles=1),)),
    ))
    with pytest.raises(ProgramError) as e:
        program.validate(SMALL)
    msg = str(e.value)
    assert "step 1: 'left_finger_mimic' is not commandable, it follows 'left_wrist'" in msg
    assert "command 'left_wrist' instead" in msg
    assert "step 2: 'camera_mount' cannot be commanded (ball joints" in msg


def test_too_fast_oscillation_rejected():
    program = MotionProgram((sm(1, 0, 0.5, {}, (Oscillation("head_yaw", 0.1, cycles=4),)),))
    with pytest.raises(ProgramError, match=r"step 1: oscillation of 'head_yaw' runs at 8 Hz"):
        program.validate(SMALL)


def test_targets_clipped_and_recorded():
    program = MotionProgram((sm(1, 0, 1, {"left_elbow": 3.0, "head_yaw": 0.2}),
                             sm(2, 1, 2, {"torso_lift": -0.1})))
    out = program.validate(SMALL)
    assert out.step(1).targets == {"left_elbow": 2.5, "head_yaw": 0.2}
    assert out.step(2).targets == {"torso_lift": 0.0}
    assert out.clipped == (Clip(1, "left_elbow", 3.0, 2.5), Clip(2, "torso_lift", -0.1, 0.0))
    assert out.robot == "tiny"
    assert "step 1: left_elbow target 3.0 clipped to 2.5" == out.clipped[0].describe()


def test_amplitude_reduced_to_fit_about_the_target_or_held_value():
    wave = Oscillation("left_wrist", 0.5, cycles=2)
    program = MotionProgram((
        sm(1, 0, 1, {"left_wrist": 1.4}, (wave,)),    # room 0.2 above
        sm(2, 1, 2, {}, (wave,)),                     # held at 1.4 from step 1
        sm(3, 2, 3, {"left_wrist": 1.6}, (wave,)),    # on the limit: dropped
        sm(4, 3, 4, {"head_yaw": 0.0}, (Oscillation("head_yaw", 0.3, cycles=1),)),  # fits
    ))
    out = program.validate(SMALL)
    assert out.step(1).oscillations[0].amplitude == pytest.approx(0.2)
    assert out.step(2).oscillations[0].amplitude == pytest.approx(0.2)
    assert out.step(3).oscillations == ()
    assert out.step(4).oscillations == program.step(4).oscillations
    assert [(c.step, c.what, c.applied) for c in out.clipped] == [
        (1, "amplitude", pytest.approx(0.2)), (2, "amplitude", pytest.approx(0.2)),
        (3, "amplitude", 0.0)]


@FAST
@given(st.sampled_from(PROFILES).flatmap(lambda p: st.tuples(st.just(p), programs(p))))
def test_validate_clips_exactly_what_is_outside_and_is_idempotent(case):
    profile, program = case
    out = program.validate(profile)
    recorded = {(c.step, c.joint, c.what): c for c in out.clipped}
    for before, after in zip(program.steps, out.steps, strict=True):
        for name, v in before.targets.items():
            j = profile.joint(name)
            assert after.targets[name] == j.clip(v)
            assert ((before.step, name, "target") in recorded) == (not j.lower <= v <= j.upper)
        for o in after.oscillations:
            j = profile.joint(o.joint)
            centre = after.targets.get(o.joint)
            if centre is not None:
                assert j.lower - 1e-9 <= centre - o.amplitude
                assert centre + o.amplitude <= j.upper + 1e-9
    assert out.validate(profile) == out


# --- editing, from_plan -----------------------------------------------------------------

def test_with_step_replaces_and_drops_its_clips():
    program = MotionProgram((sm(1, 0, 1, {"left_elbow": 3.0}), sm(2, 1, 2, {"head_yaw": 9.0})))
    program = program.validate(SMALL)
    new = program.with_step(1, sm(1, 0, 1, {"left_elbow": 1.0}))
    assert new.step(1).targets == {"left_elbow": 1.0}
    assert [c.step for c in new.clipped] == [2]
    with pytest.raises(ProgramError, match="numbered step 2 but replaces step 1"):
        program.with_step(1, sm(2, 0, 1))
    with pytest.raises(ProgramError, match="no step 3; the program has steps 1..2"):
        program.with_step(3, sm(3, 2, 3))
    with pytest.raises(ProgramError, match="step 2 starts at 1.0 s, before step 1 ends at 1.5 s"):
        program.with_step(1, sm(1, 0, 1.5))


def test_from_plan_copies_timing_and_text():
    plan = Plan("wave", (Step(1, "raise arm", 0, 1), Step(2, "wave hand", 1.5, 3)))
    replies = [{"step": 1, "targets": {"left_shoulder": 1.0}, "oscillations": []},
               {"targets": {}, "oscillations": [
                   {"joint": "left_wrist", "amplitude": 0.3, "frequency_hz": 2}]}]
    program = MotionProgram.from_plan(plan, replies, robot="tiny")
    assert [(s.start, s.end, s.description) for s in program.steps] == [
        (0.0, 1.0, "raise arm"), (1.5, 3.0, "wave hand")]
    assert program.action == "wave" and program.robot == "tiny"
    assert MotionProgram.from_plan(plan, {2: replies[1], 1: replies[0]}) == attrs.evolve(
        program, robot="")
    with pytest.raises(ProgramError, match="plan has 2 steps but 1 step motions"):
        MotionProgram.from_plan(plan, replies[:1])
    with pytest.raises(ProgramError, match="no motion given for step 2 \\('wave hand'\\)"):
        MotionProgram.from_plan(plan, {1: replies[0]})
    with pytest.raises(ProgramError, match="reply for step 2 is numbered step 1"):
        MotionProgram.from_plan(plan, [replies[0], replies[0]])


# --- reply schema ------------------------------------------------------------------------

def test_schema_accepts_good_replies_and_rejects_unknown_joints():
    names = list(SMALL.joint_names)
    schema = step_motion_schema(names, {j.name: (j.lower, j.upper) for j in SMALL.joints})
    jsonschema.Draft202012Validator.check_schema(schema)
    check = jsonschema.Draft202012Validator(schema)
    good = {"step": 1, "targets": {"left_elbow": 1.0},
            "oscillations": [{"joint": "left_wrist", "amplitude": 0.2, "cycles": 2}]}
    assert check.is_valid(good)
    for bad in (
        {**good, "targets": {"left_elbw": 1.0}},
        {**good, "targets": {"left_elbow": 9.0}},
        {**good, "oscillations": [{"joint": "neck", "amplitude": 0.2, "cycles": 2}]},
        {**good, "oscillations": [{"joint": "left_wrist", "amplitude": 0, "cycles": 2}]},
        {**good, "extra": 1},
        {"step": 1, "targets": {}},
    ):
        assert not check.is_valid(bad), bad
    desc = schema["properties"]["oscillations"]["items"]["properties"]["amplitude"]
    assert desc["description"] == attrs.fields(Oscillation).amplitude.metadata["doc"]
    with pytest.raises(ProgramError):
        step_motion_schema([])


@FAST
@given(programs(SMALL))
def test_every_program_step_fits_the_schema(program):
    check = jsonschema.Draft202012Validator(step_motion_schema(SMALL.joint_names))
    for s in program.steps:
        reply = {k: v for k, v in s.to_dict().items() if k not in ("start", "end")}
        assert check.is_valid(reply)
        assert all(math.isfinite(v) for v in s.targets.values())


def test_plan_step_dicts_fit_the_planner_reply_schema_built_from_the_record():
    import jsonschema

    from crisp.schema import plan_steps_schema

    plan = Plan("wave", (Step(1, "turn", 0.0, 1.0), Step(2, "wave", 1.0, 3.0)))
    schema = plan_steps_schema()
    jsonschema.validate({"steps": plan.to_dict()["steps"]}, schema)
    item = schema["properties"]["steps"]["items"]
    assert sorted(item["required"]) == sorted(plan.to_dict()["steps"][0])
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate({"steps": [{"step": 1, "description": "x", "start": "0", "end": 1}]},
                            schema)
