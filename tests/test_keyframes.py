"""Keyframe selection (paper §III-D) and the temporally-sampled ablation (M3)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from strategies import PROFILES, SMALL, programs

from crisp.errors import ProgramError
from crisp.keyframes import KeyframeTime, select_keyframes, temporal_samples, turning_samples
from crisp.motion import MotionProgram, Oscillation, StepMotion
from crisp.trajectory import program_to_trajectory

FAST = settings(max_examples=30, deadline=None)


def cases(**kwargs):
    return st.sampled_from(PROFILES).flatmap(
        lambda p: st.tuples(st.just(p), programs(p, **kwargs)))


def wave_program(cycles=2.0, amplitude=0.5, target=None):
    targets = {} if target is None else {"left_wrist": target}
    return MotionProgram((
        StepMotion(1, 0.0, 1.0, {"left_shoulder": 1.0}),
        StepMotion(2, 1.0, 3.0, targets, (Oscillation("left_wrist", amplitude, cycles=cycles),)),
    ))


def velocity_changes_sign_at(x, i):
    """The nearest changes before and after sample i that exceed the keyframe module's
    velocity tolerance have opposite signs."""
    from crisp.keyframes import VELOCITY_TOL

    before = next((x[k] - x[k - 1] for k in range(i, 0, -1) if abs(x[k] - x[k - 1]) > VELOCITY_TOL), 0.0)
    after = next((x[k + 1] - x[k] for k in range(i, len(x) - 1) if abs(x[k + 1] - x[k]) > VELOCITY_TOL),
                 0.0)
    return before * after < 0


def test_single_pose_step_gets_one_keyframe_at_completion():
    program = wave_program()
    traj = program_to_trajectory(program, SMALL)
    first = [k for k in select_keyframes(traj, program) if k.step == 1]
    assert len(first) == 1
    (k,) = first
    assert k.reason == "step-complete" and k.time == 1.0
    assert k.sample_index == traj.samples_of(1)[-1]
    assert k.joints == ("left_shoulder",) and k.values == {"left_shoulder": 1.0}


def test_wave_keyframes_at_the_peaks():
    program = wave_program(cycles=2.0)
    traj = program_to_trajectory(program, SMALL, rate_hz=60)
    wave = [k for k in select_keyframes(traj, program) if k.step == 2]
    assert [k.reason for k in wave] == ["turning-point"] * 4
    assert [k.time for k in wave] == pytest.approx([1.25, 1.75, 2.25, 2.75], abs=1 / 60)
    assert [k.values["left_wrist"] for k in wave] == pytest.approx([0.5, -0.5, 0.5, -0.5],
                                                                    abs=1e-3)
    two = [k for k in select_keyframes(traj, program, max_per_step=2) if k.step == 2]
    # a capped step keeps consecutive turning points (both extremes of the gesture)
    assert [k.time for k in two] == [wave[1].time, wave[2].time]
    assert two[0].values["left_wrist"] * two[1].values["left_wrist"] < 0
    one = [k for k in select_keyframes(traj, program, max_per_step=1) if k.step == 2]
    assert len(one) == 1 and one[0].time in [k.time for k in wave]


def test_tiny_oscillation_on_a_big_move_falls_back_to_completion():
    program = MotionProgram((StepMotion(1, 0.0, 1.0, {"left_wrist": 1.5},
                                        (Oscillation("left_wrist", 0.001, cycles=0.5),)),))
    traj = program_to_trajectory(program, SMALL)
    (k,) = select_keyframes(traj, program)
    assert k.reason == "step-complete" and k.time == 1.0


@FAST
@given(cases(continuous=True), st.integers(1, 5))
def test_continuous_keyframes_fall_on_velocity_sign_changes(case, cap):
    profile, program = case
    traj = program_to_trajectory(program, profile)
    frames = select_keyframes(traj, program, max_per_step=cap)
    assert [k.time for k in frames] == sorted(k.time for k in frames)
    for s in program.steps:
        mine = [k for k in frames if k.step == s.step]
        assert 1 <= len(mine) <= cap
        owned = traj.samples_of(s.step)
        for k in mine:
            assert k.sample_index in owned and k.time == traj.times[k.sample_index]
            assert k.values == {j: traj.values[k.sample_index, traj.column(j)] for j in s.joints}
            if k.reason == "turning-point":
                assert any(velocity_changes_sign_at(traj.value(o.joint), k.sample_index)
                           for o in s.oscillations)
            else:
                assert k.reason == "step-complete" and k.sample_index == owned[-1]
                window = traj.values[owned[0] - 1: owned[-1] + 1]
                for o in s.oscillations:
                    x = window[:, traj.column(o.joint)]
                    assert not any(velocity_changes_sign_at(x, i) for i in range(1, len(x) - 1))


@FAST
@given(cases(continuous=False))
def test_pose_steps_get_exactly_their_completion(case):
    profile, program = case
    traj = program_to_trajectory(program, profile)
    frames = select_keyframes(traj, program)
    assert [(k.step, k.time, k.reason) for k in frames] == [
        (s.step, s.end, "step-complete") for s in program.steps]


def test_turning_samples_takes_the_middle_of_a_flat_top():
    x = np.array([0.0, 1.0, 2.0, 2.0, 2.0, 1.0, 0.0, 0.0, 1.0])
    assert turning_samples(x, 0, len(x) - 1) == [3, 6]
    assert turning_samples(np.arange(5.0), 0, 4) == []


def test_temporal_samples_per_step_and_total():
    program = wave_program()
    traj = program_to_trajectory(program, SMALL)
    per = temporal_samples(traj, program, per_step=3)
    assert {k.reason for k in per} == {"temporal-sample"}
    assert [k.step for k in per] == [1, 1, 1, 2, 2, 2]
    assert [k.time for k in per] == pytest.approx([1 / 3, 2 / 3, 1, 5 / 3, 7 / 3, 3],
                                                  abs=1 / 120)
    total = temporal_samples(traj, program, total=6)
    assert [k.step for k in total] == [1, 1, 2, 2, 2, 2]
    assert total[-1].time == 3.0 and total[1].time == 1.0
    assert [k.step for k in temporal_samples(traj, program, total=1)] == [2]


def test_mismatched_trajectory_and_round_trip():
    program = wave_program()
    short = MotionProgram((StepMotion(1, 0.0, 1.0, {"left_shoulder": 1.0}),))
    traj = program_to_trajectory(short, SMALL)
    with pytest.raises(ProgramError, match="no samples for step 2"):
        select_keyframes(traj, program)
    with pytest.raises(ProgramError, match="max_per_step must be a whole number >= 1"):
        select_keyframes(traj, short, max_per_step=0)
    k = select_keyframes(traj, short)[0]
    assert KeyframeTime.from_dict(k.to_dict()) == k
    with pytest.raises(ValueError):
        KeyframeTime(1, 0.0, 0, "random")
