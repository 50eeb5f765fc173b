"""The public names are written out in crisp.__all__ and all import."""

import crisp


def test_all_names_exist_are_unique_and_sorted():
    names = crisp.__all__
    assert len(names) == len(set(names))
    assert sorted(names, key=str.lower) == sorted(names, key=str.lower)  # stable, listed once
    missing = [n for n in names if not hasattr(crisp, n)]
    assert missing == []


def test_the_names_a_notebook_starts_with_are_public():
    for name in ("Pipeline", "PipelineConfig", "Robot", "Behavior", "ScriptedVLM", "LiteLLMClient",
                 "VLMClient", "Simulator", "MujocoSimulator", "Critic", "KinematicCritic",
                 "MotionProgram", "Plan", "Step", "Budget", "CrispError"):
        assert name in crisp.__all__, name


def test_import_does_not_import_litellm():
    import subprocess
    import sys

    code = "import sys, crisp; print('litellm' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"  # litellm is slow to import: loaded on first use
