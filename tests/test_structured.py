import asyncio
import json

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from crisp.backends.scripted import ScriptedVLM
from crisp.backends.structured import aask_json, ask_json, check_reply, parse_json_reply, validate
from crisp.backends.vlm import Reply, Request
from crisp.errors import CrispError, ModelOutputError

SCHEMA = {
    "type": "object",
    "properties": {"score": {"type": "integer", "minimum": 0, "maximum": 10}},
    "required": ["score"],
}


@pytest.mark.parametrize(
    "text, expected",
    [
        ('{"score": 3}', {"score": 3}),
        ('```json\n{"score": 3}\n```', {"score": 3}),
        ('Here you go:\n```\n{"score": 3}\n```\nHope that helps.', {"score": 3}),
        ('Sure. {"score": 3, "why": "a } in text",} Thanks!', {"score": 3, "why": "a } in text"}),
        ('{"a": [1, 2,], "b": {"c": "x,]"},}', {"a": [1, 2], "b": {"c": "x,]"}}),
        ('I rate 3 points: {"score": 3}', {"score": 3}),
        ('[1, 2, 3]', [1, 2, 3]),
        ('\ufeff {"s": "esc \\" quote,}"}', {"s": 'esc " quote,}'}),
    ],
)
def test_almost_json_is_repaired(text, expected):
    assert parse_json_reply(text) == expected


@pytest.mark.parametrize("text", ["", "no json here", '{"a": ', "{'a': 1}", "```json\n```"])
def test_unrecoverable_replies_raise_model_output_error_with_raw(text):
    with pytest.raises(ModelOutputError) as e:
        parse_json_reply(text, stage="critic")
    assert e.value.stage == "critic"
    assert e.value.raw == text


def test_validate_names_the_path_and_problem():
    assert validate({"score": 3}, SCHEMA) == []
    errs = validate({"score": 11}, SCHEMA)
    assert len(errs) == 1 and "$['score']" in errs[0] and "maximum" in errs[0]
    assert "required" in validate({}, SCHEMA)[0]
    with pytest.raises(CrispError, match="schema is invalid"):
        validate({}, {"type": "no-such-type"})


def test_ask_json_reasks_with_the_validation_error():
    vlm = ScriptedVLM(['{"score": 42}', "```json\n{\"score\": 4}\n```"])
    reply = ask_json(vlm, Request("critic", "rate", schema=SCHEMA))
    assert reply.parsed == {"score": 4}
    assert len(vlm.history) == 2
    second = vlm.history[1].messages
    assert [m.role for m in second] == ["user", "assistant", "user"]
    assert second[1].text == '{"score": 42}'
    assert "maximum" in second[2].text and "$['score']" in second[2].text


def test_ask_json_gives_up_after_max_reasks():
    vlm = ScriptedVLM(["nope", "still nope", "never"])
    with pytest.raises(ModelOutputError) as e:
        ask_json(vlm, Request("critic", "rate", schema=SCHEMA), max_reasks=1)
    assert len(vlm.history) == 2
    assert e.value.stage == "critic" and e.value.raw == "still nope"
    assert "after 2 attempt(s)" in str(e.value) and "max_reasks" in str(e.value)


def test_ask_json_recovers_from_injected_malformed_reply_async():
    vlm = ScriptedVLM(['{"score": 1}'], faults={0: "malformed"})
    reply = asyncio.run(aask_json(vlm, Request("critic", "rate", schema=SCHEMA)))
    assert reply.parsed == {"score": 1}
    assert "not JSON" in vlm.history[1].messages[-1].text


def test_zero_reasks_means_one_attempt():
    vlm = ScriptedVLM(["x", '{"score": 1}'])
    with pytest.raises(ModelOutputError):
        ask_json(vlm, Request("s", "q", schema=SCHEMA), max_reasks=0)
    assert len(vlm.history) == 1


json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.text(max_size=8),
    lambda c: st.lists(c, max_size=3) | st.dictionaries(st.text(max_size=5), c, max_size=3),
    max_leaves=10,
)


@settings(max_examples=300, deadline=None)
@given(st.one_of(
    st.text(max_size=300),
    st.text(alphabet='{}[]",:\\ `json\n0123456789.-etrufalsn', max_size=200),
    json_values.map(lambda v: "Answer: " + json.dumps(v) + ",} ```"),
))
def test_arbitrary_reply_bodies_never_crash_the_parser(text):
    try:
        parse_json_reply(text, stage="fuzz")
    except ModelOutputError:
        pass
    value, problem = check_reply(Reply(text), SCHEMA, "fuzz")
    assert (value is None) == bool(problem)
    if value is not None:
        assert validate(value, SCHEMA) == []


def test_deep_nesting_is_an_output_error_not_a_recursion_crash():
    with pytest.raises(ModelOutputError):
        parse_json_reply("[" * 100_000)
    parse_json_reply("[" * 50 + "]" * 50)


@pytest.mark.parametrize("text", ["`" * 60_000, "{" * 60_000 + "}", '"' * 60_000, "[1," * 30_000])
def test_adversarial_long_replies_are_handled_quickly(text):
    import time

    t = time.perf_counter()
    try:
        parse_json_reply(text)
    except ModelOutputError:
        pass
    assert time.perf_counter() - t < 2.0
