import asyncio
import json

import numpy as np
import pytest

from crisp.backends.recording import RecordingClient
from crisp.backends.scripted import ScriptedVLM
from crisp.backends.structured import ask_json
from crisp.backends.vlm import ImagePart, Message, Reply, Request
from crisp.errors import ArtifactError, BudgetExceeded, CrispError, TransientModelError
from crisp.ledger import Budget, Ledger, LedgerTotals
from crisp.secrets import REDACTED, scrub, scrub_obj


def _img(seed):
    return np.full((6, 8, 3), seed, np.uint8)


def _lines(ledger):
    return [json.loads(x) for x in ledger.path.read_text().splitlines()]


def test_every_exchange_is_a_line_and_images_are_stored_once(tmp_path):
    ledger = Ledger(tmp_path)
    client = RecordingClient(ScriptedVLM({"critic": "good", "plan": "p"}), ledger)
    for stage in ("critic", "critic", "plan"):
        client.complete(Request(stage, [Message.user("look", _img(1), _img(2))]))
    lines = _lines(ledger)
    assert [x["stage"] for x in lines] == ["critic", "critic", "plan"]
    assert [x["seq"] for x in lines] == [1, 2, 3]
    h1 = ImagePart(_img(1)).sha256
    assert lines[0]["image_hashes"] == [h1, ImagePart(_img(2)).sha256]
    assert lines[0]["messages"][0]["parts"][0] == {"text": "look"}
    assert lines[0]["reply"] == "good" and lines[0]["images"] == 2
    assert sorted(p.name for p in (tmp_path / "images").iterdir()) == sorted(
        f"{h}.png" for h in lines[0]["image_hashes"])
    assert (tmp_path / "images" / f"{h1}.png").read_bytes() == ImagePart(_img(1)).png
    t = ledger.totals()
    assert (t.run.calls, t.run.images) == (3, 6)
    assert (t.stages["critic"].calls, t.stages["plan"].images) == (2, 2)
    json.dumps(t.to_dict())  # JSON-able for run.json


def test_totals_cost_unknown_and_cached(tmp_path):
    ledger = Ledger(tmp_path)
    req = Request("critic", "q")
    ledger.record(req, Reply("a", cost=0.25, tokens_in=10, tokens_out=5, attempts=2))
    ledger.record(req, Reply("b", cost=None, tokens_in=4, tokens_out=1))
    ledger.record(req, Reply("c", cost=0.0, tokens_in=10, cached=True, attempts=0))
    run = ledger.totals().run
    assert (run.calls, run.cached, run.attempts) == (3, 1, 3)
    assert run.cost == 0.25 and run.unknown_cost == 1
    assert (run.tokens_in, run.tokens_out) == (14, 6)
    assert _lines(ledger)[1]["cost"] == "unknown"


def test_resumed_ledger_continues_and_counts_earlier_lines(tmp_path):
    first = Ledger(tmp_path)
    first.record(Request("plan", "a"), Reply("x", cost=0.1, latency_s=0.5))
    second = Ledger(tmp_path)
    second.record(Request("critic", "b"), Reply("y", cost=0.2, latency_s=0.25))
    t = second.totals()
    assert t.run.calls == 2 and abs(t.run.cost - 0.3) < 1e-12
    assert set(t.stages) == {"plan", "critic"}
    assert [x["seq"] for x in _lines(second)] == [1, 2]
    assert len({x["session"] for x in _lines(second)}) == 2
    assert abs(t.wall_s - 0.75) < 0.05  # the two sessions' spans, not the gap between them


def test_torn_last_line_is_ignored_but_garbage_is_an_error(tmp_path):
    Ledger(tmp_path).record(Request("plan", "a"), Reply("x"))
    with open(tmp_path / "ledger.jsonl", "a") as f:
        f.write('{"seq": 2, "stage": "pl')
    assert Ledger(tmp_path).totals().run.calls == 1
    (tmp_path / "ledger.jsonl").write_text("not json\n")
    with pytest.raises(ArtifactError, match="line 1 is not JSON"):
        Ledger(tmp_path)


def test_errors_are_recorded_and_reraised(tmp_path):
    ledger = Ledger(tmp_path)
    client = RecordingClient(ScriptedVLM(["ok"], faults={0: "timeout"}), ledger)
    with pytest.raises(TransientModelError):
        client.complete(Request("critic", "q"))
    client.complete(Request("critic", "q"))
    lines = _lines(ledger)
    assert "timeout" in lines[0]["error"] and lines[0]["reply"] is None
    assert lines[1]["error"] is None
    assert ledger.totals().run.failed == 1


def test_budget_refuses_before_the_call_and_records_it(tmp_path):
    ledger = Ledger(tmp_path)
    vlm = ScriptedVLM(lambda r: "ok")
    client = RecordingClient(vlm, ledger, Budget(max_calls=2))
    client.complete(Request("a", "1"))
    client.complete(Request("a", "2"))
    with pytest.raises(BudgetExceeded, match="max_calls=2") as e:
        client.complete(Request("a", "3"))
    assert "ledger.jsonl" in str(e.value)
    assert len(vlm.history) == 2  # the model was never asked
    lines = _lines(ledger)
    assert len(lines) == 3 and lines[2]["refused"].startswith("max_calls")
    assert ledger.totals().run.calls == 2  # a refusal is not a call


def test_image_and_cost_budgets(tmp_path):
    ledger = Ledger(tmp_path)
    vlm = ScriptedVLM(lambda r: Reply("ok", cost=0.6))
    client = RecordingClient(vlm, ledger, Budget(max_images=3, max_cost=1.0))
    client.complete(Request("a", [Message.user("x", _img(1), _img(2))]))
    with pytest.raises(BudgetExceeded, match="max_images=3"):
        client.complete(Request("a", [Message.user("x", _img(1), _img(2))]))
    client.complete(Request("a", "text only"))
    with pytest.raises(BudgetExceeded, match="max_cost=1.0"):
        client.complete(Request("a", "more"))
    with pytest.raises(BudgetExceeded, match="max_wall_s"):
        RecordingClient(vlm, ledger, Budget(max_wall_s=0.0)).complete(Request("a", "x"))
    with pytest.raises(CrispError, match="needs a Ledger"):
        RecordingClient(vlm, None, Budget(max_calls=1))
    with pytest.raises(ValueError):
        Budget(max_calls=-1)


def test_concurrent_calls_cannot_overshoot_the_budget(tmp_path):
    class Slow(ScriptedVLM):
        async def acomplete(self, request):
            await asyncio.sleep(0.02)
            return self.complete(request)

    ledger = Ledger(tmp_path)
    vlm = Slow(lambda r: "ok")
    client = RecordingClient(vlm, ledger, Budget(max_calls=5))

    async def main():
        return await asyncio.gather(
            *[client.acomplete(Request("a", str(i))) for i in range(12)], return_exceptions=True)

    results = asyncio.run(main())
    assert sum(isinstance(r, Reply) for r in results) == 5
    assert sum(isinstance(r, BudgetExceeded) for r in results) == 7
    assert len(vlm.history) == 5 and ledger.totals().run.calls == 5


def test_scripted_run_through_ask_json_records_every_attempt(tmp_path):
    ledger = Ledger(tmp_path)
    client = RecordingClient(ScriptedVLM(["not json", '{"score": 2}']), ledger)
    schema = {"type": "object", "required": ["score"]}
    assert ask_json(client, Request("critic", "rate", schema=schema)).parsed == {"score": 2}
    lines = _lines(ledger)
    assert [x["reply"] for x in lines] == ["not json", '{"score": 2}']
    assert lines[0]["schema"] == schema
    assert len(lines[1]["messages"]) == 3  # the re-ask carries the error


def test_secrets_are_scrubbed_from_ledger_lines(tmp_path, monkeypatch):
    key = "sk-proj-abcdefghijklmnop1234"
    monkeypatch.setenv("MY_SERVICE_TOKEN", "tok_9f8e7d6c5b4a")
    ledger = Ledger(tmp_path)
    client = RecordingClient(ScriptedVLM([f"echo {key} and tok_9f8e7d6c5b4a"]), ledger)
    client.complete(Request("s", f"my key is {key}; Authorization: Bearer abcdefghijklmnopq"))
    text = ledger.path.read_text()
    assert key not in text and "tok_9f8e7d6c5b4a" not in text and "abcdefghijklmnopq" not in text
    assert REDACTED in text


def test_scrub_patterns():
    env = {"OPENAI_API_KEY": "plainvalue123", "HOME": "/root", "SHORT_KEY": "abc"}
    assert scrub("x plainvalue123 y", env) == f"x {REDACTED} y"
    assert scrub("HOME is /root, abc", env) == "HOME is /root, abc"
    assert scrub('{"api_key": "zzzzzzzzzz"}', {}) == f'{{"api_key": "{REDACTED}"}}'
    assert scrub("sk-ant-api03-xxxxxxxxxx", {}) == REDACTED
    assert scrub_obj({"a": ["Bearer abcdefghij123"], "n": 3}, {}) == {"a": [REDACTED], "n": 3}


def test_empty_totals_record():
    assert LedgerTotals().run.calls == 0 and LedgerTotals().stages == {}
