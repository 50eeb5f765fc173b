import pytest

from crisp.backends.scripted import MALFORMED_TEXT, ScriptedVLM
from crisp.backends.vlm import Message, Reply, Request
from crisp.errors import CrispError, TransientModelError, UnknownNameError


def test_list_replies_in_order_and_history():
    vlm = ScriptedVLM(["a", {"k": 1}, Reply("r", model="own")])
    texts = [vlm.complete(Request("s", str(i))).text for i in range(3)]
    assert texts == ["a", '{"k": 1}', "r"]
    assert [r.messages[0].text for r in vlm.history] == ["0", "1", "2"]
    with pytest.raises(CrispError, match="ran out of replies after 3"):
        vlm.complete(Request("s", "more"))


def test_mapping_by_stage_and_function():
    vlm = ScriptedVLM({"plan": ["p1", "p2"], "critic": "always"})
    assert vlm.complete(Request("critic", "x")).text == "always"
    assert vlm.complete(Request("plan", "x")).text == "p1"
    assert vlm.complete(Request("critic", "x")).text == "always"
    assert vlm.complete(Request("plan", "x")).text == "p2"
    with pytest.raises(UnknownNameError, match="did you mean 'critic'"):
        vlm.complete(Request("critc", "x"))
    fn = ScriptedVLM(lambda req: f"echo {req.stage}")
    assert fn.complete(Request("refine", "x")).text == "echo refine"


def test_faults_at_given_calls_do_not_consume_replies():
    vlm = ScriptedVLM(["ok1", "ok2"], faults={0: "timeout", 2: "malformed", 3: "rate_limit"})
    with pytest.raises(TransientModelError) as e:
        vlm.complete(Request("s", "x"))
    assert e.value.kind == "timeout"
    assert vlm.complete(Request("s", "x")).text == "ok1"
    assert vlm.complete(Request("s", "x")).text == MALFORMED_TEXT
    with pytest.raises(TransientModelError) as e:
        vlm.complete(Request("s", "x"))
    assert e.value.kind == "rate_limit"
    assert vlm.complete(Request("s", "x")).text == "ok2"
    assert len(vlm.history) == 5


def test_fault_rate_is_reproducible():
    def run(seed):
        vlm = ScriptedVLM(lambda r: "ok", fault_rate=0.3, fault_kinds=["server_error"], seed=seed)
        out = []
        for _ in range(50):
            try:
                vlm.complete(Request("s", "x"))
                out.append(0)
            except TransientModelError:
                out.append(1)
        return out

    assert run(1) == run(1)
    assert 5 <= sum(run(1)) <= 25


def test_exception_entries_and_bad_config():
    vlm = ScriptedVLM([ValueError("boom")])
    with pytest.raises(ValueError, match="boom"):
        vlm.complete(Request("s", "x"))
    with pytest.raises(UnknownNameError, match="did you mean 'timeout'"):
        ScriptedVLM(["a"], faults={0: "timout"})
    with pytest.raises(CrispError, match="wrap it in a list"):
        ScriptedVLM("a")
    with pytest.raises(CrispError, match="is a int"):
        ScriptedVLM([3]).complete(Request("s", "x"))


def test_reply_accounting():
    import numpy as np

    vlm = ScriptedVLM(["a"], model="fake-critic", supports_schema=True)
    r = vlm.complete(Request("s", [Message.user("x", np.zeros((2, 2, 3), np.uint8))]))
    assert (r.model, r.images, r.cost, r.attempts) == ("fake-critic", 1, 0.0, 1)
    assert vlm.supports_schema
