"""Program -> trajectory: limits, continuity, targets, holds, file formats."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from strategies import PROFILES, SMALL, programs

from crisp.errors import ProgramError, UnknownNameError
from crisp.motion import MotionProgram, Oscillation, StepMotion
from crisp.trajectory import Trajectory, min_jerk, program_to_trajectory

FAST = settings(max_examples=30, deadline=None)
cases = st.sampled_from(PROFILES).flatmap(lambda p: st.tuples(st.just(p), programs(p)))


def limits(profile):
    return (np.array([j.lower for j in profile.joints]),
            np.array([j.upper for j in profile.joints]))


@FAST
@given(cases, st.sampled_from([30.0, 60.0]))
def test_samples_stay_inside_limits_and_times_are_well_formed(case, rate):
    profile, program = case
    traj = program_to_trajectory(program, profile, rate_hz=rate, hold_s=0.5)
    lower, upper = limits(profile)
    assert np.all(traj.values >= lower) and np.all(traj.values <= upper)
    assert traj.joint_names == profile.joint_names
    assert traj.times[0] == 0.0
    assert traj.times[-1] == pytest.approx(program.duration + 0.5, abs=1e-12)
    assert np.all(np.diff(traj.times) > 0)
    assert np.max(np.diff(traj.times)) <= 1.05 / rate
    boundaries = {t for s in program.steps for t in (s.start, s.end)}
    assert boundaries <= set(traj.times.tolist())
    for s in program.steps:
        owned = (traj.times > s.start) & (traj.times <= s.end)
        assert np.all(traj.step_of_sample[owned] == s.step)
    in_no_step = ~np.isin(traj.step_of_sample, [s.step for s in program.steps])
    assert np.all(traj.step_of_sample[in_no_step] == 0)
    assert np.all(traj.step_of_sample[traj.times > program.duration] == 0)


@FAST
@given(cases)
def test_change_per_sample_is_bounded_by_peak_velocities(case):
    profile, program = case
    traj = program_to_trajectory(program, profile)
    program = program.validate(profile)
    dt = np.diff(traj.times)
    change = np.abs(np.diff(traj.values, axis=0))
    for i in range(1, len(traj)):
        k = traj.step_of_sample[i]
        if k == 0:
            assert np.all(change[i - 1] == 0), f"moved during a hold at t={traj.times[i]}"
            continue
        s = program.step(k)
        p0 = traj.values[traj.samples_of(k)[0] - 1]
        for c, name in enumerate(traj.joint_names):
            bound = 0.0
            if name in s.targets:
                bound += 1.875 * abs(s.targets[name] - p0[c]) / s.duration
            for o in s.oscillations:
                if o.joint == name:
                    bound += math.pi * o.half_cycles(s.duration) * o.amplitude / s.duration
            assert change[i - 1, c] <= bound * dt[i - 1] + 1e-9, (k, name)


@FAST
@given(cases)
def test_targets_reached_at_step_end_and_others_hold(case):
    profile, program = case
    traj = program_to_trajectory(program, profile)
    program = program.validate(profile)
    for s in program.steps:
        owned = traj.samples_of(s.step)
        end = owned[-1]
        assert traj.times[end] == s.end
        for name, target in s.targets.items():
            assert traj.values[end, traj.column(name)] == target
        window = np.concatenate([[owned[0] - 1], owned])
        for c, name in enumerate(traj.joint_names):
            if name not in s.joints:
                assert np.all(traj.values[window, c] == traj.values[window[0], c])


def test_min_jerk_profile_shape():
    u = np.linspace(0, 1, 101)
    m = min_jerk(u)
    assert m[0] == 0.0 and m[-1] == 1.0 and m[50] == pytest.approx(0.5)
    assert np.all(np.diff(m) > 0)
    assert np.max(np.diff(m) / np.diff(u)) == pytest.approx(1.875, rel=1e-3)


def test_step_from_rest_is_min_jerk_and_holds_in_gaps():
    program = MotionProgram((
        StepMotion(1, 0.5, 1.5, {"left_elbow": 2.0}),
        StepMotion(2, 2.0, 3.0, {"left_elbow": 1.0}),
    ))
    traj = program_to_trajectory(program, SMALL, rate_hz=100, hold_s=0.25)
    elbow = traj.value("left_elbow")
    assert np.all(elbow[traj.times <= 0.5] == 0.0)
    assert traj.at(1.0)["left_elbow"] == pytest.approx(1.0)
    assert traj.at(1.25)["left_elbow"] == pytest.approx(2.0 * min_jerk(np.array(0.75)))
    assert np.all(elbow[(traj.times >= 1.5) & (traj.times <= 2.0)] == 2.0)
    assert np.all(elbow[traj.times >= 3.0] == 1.0)
    assert traj.duration == pytest.approx(3.25)
    shoulder = traj.value("left_shoulder")
    assert np.all(shoulder == 0.2)


def test_oscillation_rides_on_target_with_whole_half_cycles():
    wave = Oscillation("left_wrist", 0.5, frequency_hz=1.2)   # 2.4 half cycles -> 2
    program = MotionProgram((StepMotion(1, 0.0, 1.0, {}, (wave,)),))
    traj = program_to_trajectory(program, SMALL, rate_hz=200, hold_s=0.0)
    wrist = traj.value("left_wrist")
    assert traj.at(0.25)["left_wrist"] == pytest.approx(0.5)
    assert traj.at(0.75)["left_wrist"] == pytest.approx(-0.5)
    assert wrist[0] == 0.0 and wrist[-1] == 0.0
    assert traj.times[-1] == 1.0


def test_clipping_is_the_last_operation():
    wave = Oscillation("left_elbow", 1.0, cycles=2)
    program = MotionProgram((StepMotion(1, 0.0, 2.0, {"left_elbow": 0.2}, (wave,)),))
    traj = program_to_trajectory(program, SMALL)
    elbow = traj.value("left_elbow")
    assert elbow.min() == 0.0 and elbow.max() <= 2.5
    assert np.sum(elbow == 0.0) > 3   # flat against the lower limit for a while


def test_start_pose_and_parameters():
    program = MotionProgram((StepMotion(1, 0.0, 1.0, {"head_yaw": 1.0}),))
    traj = program_to_trajectory(program, SMALL, start_pose={"head_pitch": 0.3, "head_yaw": 9})
    assert traj.values[0, traj.column("head_pitch")] == 0.3
    assert traj.values[0, traj.column("head_yaw")] == 1.5
    assert np.all(traj.value("head_pitch") == 0.3)
    with pytest.raises(UnknownNameError, match="'head_yw'.*did you mean 'head_yaw'"):
        program_to_trajectory(program, SMALL, start_pose={"head_yw": 0.0})
    with pytest.raises(ProgramError, match="rate_hz > 0"):
        program_to_trajectory(program, SMALL, rate_hz=0)
    with pytest.raises(ProgramError, match="step 1: unknown joint 'neck'"):
        program_to_trajectory(MotionProgram((StepMotion(1, 0, 1, {"neck": 1.0}),)), SMALL)


@FAST
@given(programs(SMALL, max_steps=2))
def test_json_round_trip(program):
    traj = program_to_trajectory(program, SMALL)
    again = Trajectory.from_json(traj.to_json())
    assert again.joint_names == traj.joint_names and again.rate_hz == traj.rate_hz
    assert np.array_equal(again.times, traj.times)
    assert np.array_equal(again.values, traj.values)
    assert np.array_equal(again.step_of_sample, traj.step_of_sample)


def test_files(tmp_path):
    program = MotionProgram((StepMotion(1, 0.0, 1.0, {"head_yaw": 1.0}),))
    traj = program_to_trajectory(program, SMALL, rate_hz=10, hold_s=0.0)
    traj.to_json(tmp_path / "t.json")
    again = Trajectory.from_json(tmp_path / "t.json")
    assert np.array_equal(again.values, traj.values)
    assert Trajectory.from_json(str(tmp_path / "t.json")).times.tolist() == traj.times.tolist()
    traj.to_csv(tmp_path / "t.csv")
    lines = (tmp_path / "t.csv").read_text().splitlines()
    assert lines[0] == "time," + ",".join(SMALL.joint_names)
    assert len(lines) == len(traj) + 1
    last = [float(x) for x in lines[-1].split(",")]
    assert last[0] == 1.0 and last[1 + traj.column("head_yaw")] == 1.0
    (tmp_path / "bad.json").write_text("{\n nope")
    with pytest.raises(ProgramError, match="bad.json: invalid JSON at line 2"):
        Trajectory.from_json(tmp_path / "bad.json")


def test_record_checks_and_lookup():
    with pytest.raises(ProgramError, match="shape"):
        Trajectory([0.0, 1.0], ("a", "b"), [[0.0], [1.0]], [0, 0], 1.0)
    with pytest.raises(ProgramError, match="strictly increasing"):
        Trajectory([0.0, 0.0], ("a",), [[0.0], [1.0]], [0, 0], 1.0)
    with pytest.raises(ProgramError, match="finite"):
        Trajectory([0.0, 1.0], ("a",), [[0.0], [math.nan]], [0, 0], 1.0)
    t = Trajectory([0.0, 1.0, 2.0], ("a", "b"), [[0, 0], [1, 2], [1, 4]], [0, 1, 0], 1.0)
    assert t.at(0.5) == {"a": 0.5, "b": 1.0} and t.at(5.0) == {"a": 1.0, "b": 4.0}
    assert t.index_at(1.4) == 1 and t.samples_of(1).tolist() == [1]
    with pytest.raises(UnknownNameError, match="known: a, b"):
        t.value("c")
    with pytest.raises(ValueError):
        t.values[0, 0] = 3.0
