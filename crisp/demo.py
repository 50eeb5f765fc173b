"""`crisp demo`: the whole pipeline offline, answered by a ScriptedVLM.

The scripted model answers the pipeline's real requests (it reads the stage, the robot and
the step number from each request), so the demo goes through exactly the code path a real
model goes through: prompts, images, schema validation, the ledger. It is labelled
``scripted`` in the output and in run.json.
"""

from __future__ import annotations

import json
import re
from typing import Any

from crisp.backends.scripted import ScriptedVLM
from crisp.backends.vlm import Request

SCENARIO = "A person waves their hand to greet you."

#: Per robot: the translation, the timed steps, and per step (candidates, motion).
SCRIPTS: dict[str, dict[str, Any]] = {
    "tabletop": {
        "translation": {
            "human_response": "Smile warmly and wave back to acknowledge their greeting.",
            "robot_action": "Turn the torso and head toward the person, raise the left arm"
                            " and wave the hand with the wrist, then lower the arm.",
        },
        "steps": [
            ("Turn the torso and head slightly toward the person", 0.0, 0.8,
             ["torso_yaw", "head_pan", "head_tilt"], {"torso_yaw": 0.3, "head_pan": -0.2}, []),
            ("Raise the left arm up beside the head", 0.8, 1.8,
             ["left_shoulder_pitch", "left_shoulder_roll", "left_elbow"],
             {"left_shoulder_pitch": -2.6, "left_shoulder_roll": 0.3, "left_elbow": -0.5}, []),
            ("Wave the left hand side to side three times with the wrist", 1.8, 3.8,
             ["left_wrist", "left_elbow"], {},
             [{"joint": "left_wrist", "amplitude": 0.6, "cycles": 3}]),
            ("Lower the arm and face forward again", 3.8, 5.0,
             ["left_shoulder_pitch", "left_shoulder_roll", "left_elbow", "torso_yaw", "head_pan"],
             {"left_shoulder_pitch": 0.1, "left_shoulder_roll": 0.15, "left_elbow": -0.3,
              "torso_yaw": 0.0, "head_pan": 0.0}, []),
        ],
    },
    "unitree_g1": {
        "translation": {
            "human_response": "Smile warmly and wave back to acknowledge their greeting.",
            "robot_action": "Rotate the waist slightly toward the person, raise the right hand"
                            " beside the head with the forearm pointing up, and wave it side"
                            " to side, then lower it.",
        },
        "steps": [
            ("Rotate the waist slightly to the left to create a welcoming posture", 0.0, 1.0,
             ["waist_yaw_joint", "waist_roll_joint"], {"waist_yaw_joint": 0.2}, []),
            ("Raise the right upper arm out to the side with the forearm pointing up,"
             " palm forward", 1.0, 2.2,
             ["right_shoulder_roll_joint", "right_shoulder_pitch_joint", "right_elbow_joint",
              "right_shoulder_yaw_joint"],
             {"right_shoulder_pitch_joint": -0.2, "right_shoulder_roll_joint": -1.4,
              "right_shoulder_yaw_joint": -1.4, "right_elbow_joint": -0.15}, []),
            ("Wave the raised forearm side to side three times from the elbow", 2.2, 4.2,
             ["right_elbow_joint", "right_wrist_roll_joint", "right_wrist_yaw_joint"], {},
             [{"joint": "right_elbow_joint", "amplitude": 0.35, "cycles": 3}]),
            ("Lower the arm to the side and turn the waist back to a neutral stance", 4.2, 5.0,
             ["right_shoulder_roll_joint", "right_shoulder_pitch_joint", "right_elbow_joint",
              "right_shoulder_yaw_joint", "waist_yaw_joint"],
             {"right_shoulder_pitch_joint": 0.2, "right_shoulder_roll_joint": -0.2,
              "right_shoulder_yaw_joint": 0.0, "right_elbow_joint": 1.28,
              "waist_yaw_joint": 0.0}, []),
        ],
    },
}


def _field(pattern: str, text: str) -> str:
    match = re.search(pattern, text)
    return match.group(1) if match else ""


def demo_reply(request: Request) -> str:
    """The scripted model: a reply composed for this request of the pipeline."""
    text = "\n".join(m.text for m in request.messages if m.role == "user")
    robot = _field(r'robot "([^"]+)"', text) or _field(r'Robot "([^"]+)"', text)
    script = SCRIPTS.get(robot)
    if request.stage == "analyzer.morphology":
        facts = _field(r"Deterministic summary:\n(.+)\n", text)
        return json.dumps({"morphology": facts + " It has no face, so it cannot smile;"
                           " it greets with its arms and posture."})
    if script is None:
        return json.dumps({"error": f"the demo has no script for robot {robot!r}"})
    if request.stage == "plan.translate":
        return json.dumps(script["translation"])
    if request.stage == "plan.steps":
        steps = [{"step": i + 1, "description": s[0], "start": s[1], "end": s[2]}
                 for i, s in enumerate(script["steps"])]
        return json.dumps({"steps": steps})
    k = int(_field(r"Current step (\d+)", text) or 1)
    _, _, _, candidates, targets, oscillations = script["steps"][k - 1]
    if request.stage == "codegen.candidates":
        return json.dumps({"reasoning": "scripted: joints named after the moving parts",
                           "candidates": candidates})
    if request.stage == "codegen.motion":
        return json.dumps({"reasoning": "scripted: values read from the +/-50% panels",
                           "step": k, "targets": targets, "oscillations": oscillations})
    return json.dumps({"error": f"the demo does not script stage {request.stage!r}"})


def demo_client() -> ScriptedVLM:
    return ScriptedVLM(demo_reply, model="scripted-demo")
