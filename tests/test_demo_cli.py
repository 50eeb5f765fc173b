"""`crisp demo` and `crisp generate` from the command line (in process, via crisp.cli.main)."""

from __future__ import annotations

import json

from fake_openai import fake_server_fixture  # noqa: F401 (the fake_server fixture)
from pipeline_scripts import SCENARIO, serve_demo, wire_stage

from crisp.cli import main

SMALL = ["--size", "160x120"]


def run_json(run_dir):
    return json.loads((run_dir / "run.json").read_text())


def test_demo_runs_offline_and_says_the_model_is_scripted(tmp_path, capsys):
    assert main(["demo", "--out", str(tmp_path), "--robot", "tabletop", *SMALL,
                 "--workers", "1"]) == 0
    out = capsys.readouterr().out
    assert "SCRIPTED model" in out and "(scripted model, no API calls)" in out
    record = run_json(tmp_path / "tabletop")
    assert record["status"] == "complete"
    assert record["labels"]["scripted"] is True
    assert record["inputs"] == {"robot": "tabletop", "scenario": SCENARIO}
    assert record["models"]["planner"] == "scripted-demo"
    assert record["totals"]["run"]["calls"] == 11 and record["totals"]["run"]["images"] > 0
    for name in ("video.mp4", "keyframes.png", "program.json", "ledger.jsonl"):
        assert (tmp_path / "tabletop" / name).is_file()
    # a second demo into the same folder replaces the run instead of refusing
    assert main(["demo", "--out", str(tmp_path), "--robot", "tabletop", *SMALL,
                 "--workers", "1"]) == 0


def test_generate_without_an_api_key_is_one_line_and_exit_2(tmp_path, monkeypatch, capsys):
    monkeypatch.delenv("OPENAI_API_KEY", raising=False)
    run_dir = tmp_path / "run"
    code = main(["generate", "tabletop", "A person waves", "--model", "gpt-4o",
                 "--out", str(run_dir), *SMALL])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("crisp: error: ")
    assert "OPENAI_API_KEY" in err and "Traceback" not in err
    record = run_json(run_dir)
    assert record["status"] == "failed" and record["stopped_at"] == "analyzer"
    assert "OPENAI_API_KEY" in record["error"]


def test_generate_needs_robot_and_scenario(capsys):
    assert main(["generate", "tabletop"]) == 2
    assert "needs ROBOT" in capsys.readouterr().err


def test_generate_over_http_end_to_end(fake_server, tmp_path, monkeypatch, capsys):
    monkeypatch.delenv("OPENAI_API_KEY", raising=False)
    serve_demo(fake_server)
    run_dir = tmp_path / "run"
    code = main(["generate", "tabletop", SCENARIO, "--model", "openai/fake", "--api-base",
                 fake_server.url, "--out", str(run_dir), *SMALL, "--seed", "3"])
    out = capsys.readouterr().out
    assert code == 0
    assert f"run directory: {run_dir}" in out and "scripted" not in out
    record = run_json(run_dir)
    assert record["status"] == "complete" and record["seed"] == 3
    assert record["models"]["codegen"] == "openai/fake"
    assert record["totals"]["run"]["calls"] == fake_server.count == 11
    assert "Wave the left hand" in (run_dir / "plan.json").read_text()


def serve_bad_codegen(server):
    """The server answers like the demo, except codegen's candidates name a missing joint;
    returns a function restoring the good answers."""
    from fake_openai import FakeResponse

    serve_demo(server)
    good = server._next

    def bad(body, headers):
        if wire_stage(body) == "codegen.candidates":
            server.requests.append(body)
            return FakeResponse('{"candidates": ["tail"]}')
        return good(body, headers)

    server._next = bad
    return lambda: setattr(server, "_next", good)


def failed_generate(server, run_dir, capsys):
    args = ["--model", "openai/fake", "--api-base", server.url]
    restore = serve_bad_codegen(server)
    assert main(["generate", "tabletop", SCENARIO, *args, "--out", str(run_dir), *SMALL]) == 2
    err = capsys.readouterr().err
    errors = [line for line in err.splitlines() if line.startswith("crisp: error: ")]
    assert len(errors) == 1 and err.endswith(errors[0] + "\n")  # progress lines, then one
    assert "codegen.candidates" in errors[0] and "'tail'" in errors[0]
    record = run_json(run_dir)
    assert record["status"] == "failed" and record["stopped_at"] == "codegen"
    restore()
    return args


def test_generate_resume_after_a_failed_run(fake_server, tmp_path, monkeypatch, capsys):
    monkeypatch.delenv("OPENAI_API_KEY", raising=False)
    monkeypatch.setenv("CRISP_CACHE_DIR", str(tmp_path / "cache"))
    run_dir = tmp_path / "run"
    args = failed_generate(fake_server, run_dir, capsys)
    before = fake_server.count
    # --refresh: the bad replies are in the reply cache (see the xfail test below)
    assert main(["generate", "--resume", str(run_dir), *args, *SMALL, "--refresh"]) == 0
    assert run_json(run_dir)["status"] == "complete"
    stages = [wire_stage(b) for b in fake_server.requests[before:]]
    assert stages == ["codegen.candidates", "codegen.motion"] * 4  # no analyzer, no planner


def test_generate_resume_after_bad_replies_asks_the_model_again(fake_server, tmp_path,
                                                                 monkeypatch, capsys):
    monkeypatch.delenv("OPENAI_API_KEY", raising=False)
    monkeypatch.setenv("CRISP_CACHE_DIR", str(tmp_path / "cache"))
    run_dir = tmp_path / "run"
    args = failed_generate(fake_server, run_dir, capsys)
    assert main(["generate", "--resume", str(run_dir), *args, *SMALL]) == 0


def test_generate_twice_answers_from_the_reply_cache_unless_no_cache(fake_server, tmp_path,
                                                                      monkeypatch):
    monkeypatch.delenv("OPENAI_API_KEY", raising=False)
    monkeypatch.setenv("CRISP_CACHE_DIR", str(tmp_path / "cache"))
    serve_demo(fake_server)
    args = ["tabletop", SCENARIO, "--model", "openai/fake", "--api-base", fake_server.url, *SMALL]
    assert main(["generate", *args, "--out", str(tmp_path / "a")]) == 0
    first = fake_server.count
    assert main(["generate", *args, "--out", str(tmp_path / "b")]) == 0
    assert fake_server.count == first  # every reply came from the cache
    totals = run_json(tmp_path / "b")["totals"]["run"]
    assert totals["cached"] == totals["calls"] > 0
    for name in ("plan.json", "program.json", "trajectory.csv"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()
    assert main(["generate", *args, "--out", str(tmp_path / "c"), "--no-cache"]) == 0
    stages = [wire_stage(b) for b in fake_server.requests[first:]]
    assert stages[-10:] == ["plan.translate", "plan.steps"] + [
        "codegen.candidates", "codegen.motion"] * 4
