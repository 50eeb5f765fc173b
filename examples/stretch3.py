"""Hello Robot Stretch 3 responds to a disappointed person (paper §IV, scenario type 2).

    python examples/stretch3.py              # a real model: $CRISP_MODEL (default gpt-4o)
    python examples/stretch3.py --scripted   # offline: play the hand-written program

Needs MENAGERIE_ROOT (a local mujoco_menagerie) and, headless, MUJOCO_GL=egl. A real model
needs its key (OPENAI_API_KEY for gpt-4o); a local server needs CRISP_API_BASE instead, e.g.
CRISP_MODEL=openai/Qwen2.5-VL-7B-Instruct CRISP_API_BASE=http://localhost:8000/v1.
Without a key the script says so and plays examples/programs/stretch*.json instead.
"""

from paper_robot import run  # examples/paper_robot.py: the flow every paper robot shares

ROBOT = "hello_robot_stretch_3"
SCENARIO = "A person sighs deeply in disappointment in front of you."
PROGRAMS = "stretch*.json"  # the hand-written program played offline, in examples/programs/

# Rendering runs in spawned worker processes; the work stays under the usual guard.
if __name__ == "__main__":
    run(ROBOT, SCENARIO, PROGRAMS, slug="sigh", description="Stretch 3 responds to a sigh of disappointment.")
