"""Unitree G1 waves back at a person who greets it (paper §IV, scenario type 1).

    python examples/unitree_g1_wave.py              # a real model: $CRISP_MODEL (default gpt-4o)
    python examples/unitree_g1_wave.py --scripted   # offline: play the hand-written program

Needs MENAGERIE_ROOT (a local mujoco_menagerie) and, headless, MUJOCO_GL=egl. A real model
needs its key (OPENAI_API_KEY for gpt-4o); a local server needs CRISP_API_BASE instead, e.g.
CRISP_MODEL=openai/Qwen2.5-VL-7B-Instruct CRISP_API_BASE=http://localhost:8000/v1.
Without a key the script says so and plays examples/programs/g1_*.json instead.
"""

from paper_robot import run  # examples/paper_robot.py: the flow every paper robot shares

ROBOT = "unitree_g1"
SCENARIO = "A person waves their hand to greet you."
PROGRAMS = "g1_*.json"  # the hand-written program played offline, in examples/programs/

# Rendering runs in spawned worker processes; the work stays under the usual guard.
if __name__ == "__main__":
    run(ROBOT, SCENARIO, PROGRAMS, slug="wave", description="Unitree G1 greets a waving person.")
