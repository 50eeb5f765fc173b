"""Critics: the Motion Evaluator's judges (a VLM social critic comes with replanning)."""

from crisp.critics.critic import Critic, Critique, Evaluation, Proposal
from crisp.critics.kinematic import KinematicCritic

__all__ = ["Critic", "Critique", "Evaluation", "KinematicCritic", "Proposal"]
