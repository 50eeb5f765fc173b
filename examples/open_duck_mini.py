"""Open Duck Mini cheers with a person who dances joyfully (paper Fig. 1).

    python examples/open_duck_mini.py              # a real model: $CRISP_MODEL (default gpt-4o)
    python examples/open_duck_mini.py --scripted   # offline: play the hand-written program

Needs MENAGERIE_ROOT (a local mujoco_menagerie) and, headless, MUJOCO_GL=egl. A real model
needs its key (OPENAI_API_KEY for gpt-4o); a local server needs CRISP_API_BASE instead, e.g.
CRISP_MODEL=openai/Qwen2.5-VL-7B-Instruct CRISP_API_BASE=http://localhost:8000/v1.
Without a key the script says so and plays examples/programs/duck*.json instead.
"""

from paper_robot import run  # examples/paper_robot.py: the flow every paper robot shares

ROBOT = "open_duck_mini_v2"
SCENARIO = "A person dances joyfully in front of you."
PROGRAMS = "duck*.json"  # the hand-written program played offline, in examples/programs/

# Rendering runs in spawned worker processes; the work stays under the usual guard.
if __name__ == "__main__":
    run(ROBOT, SCENARIO, PROGRAMS, slug="dance", description="Open Duck Mini cheers a dancing person.")
