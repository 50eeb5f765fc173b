"""Body-part groups and the morphology summary, from joint and body names.

The paper's analyzer asks an LLM for a summary such as "Each arm has 7-DOF, and the waist
can move along the pitch, roll, and yaw axes". This module writes that summary from the
kinematic tree and names alone, so it is good without any model.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from typing import Any

_PARTS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("base", ("wheel", "caster")),
    ("gripper", ("gripper", "finger", "thumb", "palm", "hand", "claw")),
    ("head", ("head", "neck", "eye", "antenna", "camera", "cam")),
    ("arm", ("shoulder", "elbow", "wrist", "arm", "bicep", "forearm", "humerus")),
    ("leg", ("hip", "knee", "ankle", "leg", "foot", "toe", "thigh", "shin")),
    ("waist", ("waist",)),
    ("torso", ("torso", "spine", "trunk", "chest", "lift")),
)
_SIDES = {"left": "left", "l": "left", "right": "right", "r": "right"}
_AXES = ("roll", "pitch", "yaw")


def tokens(name: str) -> list[str]:
    """Lower-case word tokens of a name ("left_shoulder_pitch_joint" -> [left, shoulder, ...])."""
    return [t for t in re.split(r"[^a-z0-9]+|(?<=[a-z])(?=[0-9])", name.lower()) if t]


def _part(words: Iterable[str]) -> str | None:
    words = list(words)
    for part, keys in _PARTS:
        if any(w in keys or w.rstrip("s") in keys for w in words):
            return part
    return None


def _side(words: Iterable[str]) -> str | None:
    words = list(words)
    for i, w in enumerate(words):
        # "l"/"r" name a side only as a prefix ("l_hip"); "arm_l3" is link 3 of the arm
        if w in ("left", "right") or (i == 0 and w in _SIDES):
            return _SIDES[w]
    return None


def classify_groups(joints: list[dict[str, Any]]) -> dict[str, str]:
    """Map each joint name to a group such as "left arm", "head", "waist".

    A joint's own name decides first; when it names no body part, the bodies of its
    kinematic chain are read from the joint outwards to the root.
    """
    raw: dict[str, tuple[str | None, str | None]] = {}
    for spec in joints:
        words = tokens(spec["name"])
        part, side = _part(words), _side(words)
        for body in reversed(spec["chain"]):
            bwords = tokens(body)
            part = part or _part(bwords)
            side = side or _side(bwords)
        raw[spec["name"]] = (part, side)
    sided_arms = {s for p, s in raw.values() if p == "arm" and s}
    groups = {}
    for name, (part, side) in raw.items():
        part = part or "body"
        # a one-armed robot's "gripper_right_finger" is a finger of its only gripper
        if part == "gripper" and side not in sided_arms:
            side = None
        if part in ("waist", "torso", "head", "base", "body"):
            side = None
        groups[name] = f"{side} {part}" if side else part
    return groups


def axis_word(name: str, kind: str, axis: tuple[float, float, float]) -> str:
    """What a joint does, in a word or two: "pitch", "yaw", "slides vertically"..."""
    words = tokens(name)
    for a in _AXES:
        if a in words:
            return a
    k = max(range(3), key=lambda i: abs(axis[i]))
    if kind == "slide" and _part(words) == "gripper":
        return "opens/closes"
    if kind == "slide":
        return ("slides forward/back", "slides sideways", "slides up/down")[k]
    return _AXES[k]


def _joint_phrase(joint: Any) -> str:
    sided = " " in joint.group  # "left arm": the side is already said
    drop = ("joint", "left", "right", "l", "r") if sided else ("joint",)
    words = [w for w in tokens(joint.name) if w not in drop]
    words = [w for w in words if w not in _AXES]
    label = " ".join(words) or joint.name
    return f"{label} {axis_word(joint.name, joint.kind, joint.axis)}".strip()


def _list(items: list[str]) -> str:
    if len(items) <= 1:
        return "".join(items)
    return ", ".join(items[:-1]) + " and " + items[-1]


def describe(profile: Any) -> str:
    """The morphology summary of a RobotProfile, in the paper's style."""
    groups = profile.groups
    by_name = {j.name: j for j in profile.joints}
    sentences: list[str] = []
    base = "a floating base" if profile.floating_base else "a fixed base"
    sentences.append(
        f"{profile.robot} has {len(profile.joints)} commandable joints on {base}"
        + (" (the base stays where it stands during playback)." if profile.floating_base else ".")
    )
    done: set[str] = set()
    for group, names in groups.items():
        if group in done:
            continue
        side, _, part = group.partition(" ") if " " in group else ("", "", group)
        joints = [by_name[n] for n in names]
        phrases = _list([_joint_phrase(j) for j in joints])
        if side in ("left", "right"):
            other = ("right" if side == "left" else "left") + " " + part
            if other in groups and len(groups[other]) == len(names):
                done.add(other)
                sentences.append(f"Each {part} has {len(names)}-DOF ({phrases}).")
                continue
            sentences.append(f"The {group} has {len(names)}-DOF ({phrases}).")
            continue
        done.add(group)
        axes = [axis_word(j.name, j.kind, j.axis) for j in joints]
        distinct = len(set(axes)) == len(axes)
        if part in ("waist", "torso", "head") and distinct and all(a in _AXES for a in axes):
            noun = "axis" if len(axes) == 1 else "axes"
            sentences.append(f"The {part} can move along the {_list(axes)} {noun}.")
        elif len(joints) == 1 and joints[0].kind == "slide":
            sentences.append(f"The {part} {axes[0]} ({joints[0].name}, in metres).")
        else:
            sentences.append(f"The {part} has {len(names)}-DOF ({phrases}).")
    wheels = [u.name for u in profile.uncommandable if u.reason.startswith("wheel")]
    if wheels:
        sentences.append(
            f"It has a wheeled mobile base ({len(wheels)} wheels), not driven in playback."
        )
    if profile.followers:
        leaders = sorted({f.leader for f in profile.followers})
        sentences.append(
            "Coupled joints move with their leader: "
            + "; ".join(
                f"{lead} drives {', '.join(f.name for f in profile.followers if f.leader == lead)}"
                for lead in leaders
            )
            + "."
        )
    return " ".join(sentences)
