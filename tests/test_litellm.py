"""LiteLLMClient over real HTTP against the fake OpenAI-compatible server."""

import asyncio
import base64
import json
import time

import numpy as np
import pytest
from fake_openai import FakeResponse, fake_server_fixture  # noqa: F401 (the fake_server fixture)

from crisp.backends.litellm import LiteLLMClient
from crisp.backends.litellm_wire import parse_retry_after
from crisp.backends.recording import RecordingClient
from crisp.backends.structured import ask_json
from crisp.backends.vlm import ImagePart, Message, Request
from crisp.errors import CrispError, ModelCallError, ModelOutputError, TransientModelError
from crisp.ledger import Ledger

KEY = "sk-test-DONOTLEAK0123456789"
SCHEMA = {
    "type": "object",
    "properties": {"score": {"type": "integer"}, "why": {"type": "string"}},
    "required": ["score"],
}


@pytest.fixture(autouse=True)
def api_key(monkeypatch):
    monkeypatch.setenv("OPENAI_API_KEY", KEY)


def client(server, model="openai/fake-vlm", **kw):
    kw.setdefault("backoff_base", 0.001)
    kw.setdefault("max_retries", 2)
    kw.setdefault("timeout", 5.0)
    return LiteLLMClient(model, api_base=server.url, **kw)


def image(seed=0):
    return np.random.default_rng(seed).integers(0, 255, (24, 32, 3), dtype=np.uint8)


def test_text_and_image_arrive_with_png_data_uri_intact(fake_server):
    img = image()
    fake_server.push("a friendly wave")
    reply = client(fake_server, image_detail="low").complete(
        Request("critic", [Message.system("judge"), Message.user("Is this friendly?", img)]))
    assert reply.text == "a friendly wave" and reply.images == 1 and reply.attempts == 1
    assert (reply.tokens_in, reply.tokens_out) == (11, 7)
    body = fake_server.requests[0]
    assert body["model"] == "fake-vlm" and body["temperature"] == 0.0
    assert body["messages"][0] == {"role": "system", "content": "judge"}
    text, pic = body["messages"][1]["content"]
    assert text == {"type": "text", "text": "Is this friendly?"}
    assert pic["image_url"]["detail"] == "low"
    prefix, b64 = pic["image_url"]["url"].split(",", 1)
    assert prefix == "data:image/png;base64"
    assert base64.b64decode(b64) == ImagePart(img).png
    assert fake_server.headers[0]["authorization"] == f"Bearer {KEY}"


def test_json_schema_path_sends_response_format(fake_server):
    fake_server.push('{"score": 7, "why": "warm"}')
    reply = ask_json(client(fake_server, supports_schema=True),
                     Request("critic", "rate", schema=SCHEMA))
    assert reply.parsed == {"score": 7, "why": "warm"}
    rf = fake_server.requests[0]["response_format"]
    assert rf["type"] == "json_schema" and rf["json_schema"]["schema"] == SCHEMA


def test_prompt_schema_path_puts_schema_in_the_prompt(fake_server):
    fake_server.push('Sure!\n```json\n{"score": 5,}\n```')
    c = client(fake_server, supports_schema=False)
    reply = ask_json(c, Request("critic", [Message.user("rate", image())], schema=SCHEMA))
    assert reply.parsed == {"score": 5}
    body = fake_server.requests[0]
    assert "response_format" not in body
    last = body["messages"][-1]["content"][-1]["text"]
    assert "JSON Schema" in last and '"required"' in last


def test_model_capabilities_come_from_litellm_unless_overridden(fake_server):
    assert client(fake_server, model="openai/gpt-4o").supports_schema
    assert client(fake_server, model="openai/gpt-4o").supports_images
    assert not client(fake_server, model="openai/my-local-llava").supports_schema
    c = client(fake_server, supports_images=False)
    with pytest.raises(CrispError, match="supports_images=True"):
        c.complete(Request("critic", [Message.user("x", image())]))
    assert fake_server.count == 0


def test_rate_limit_then_success_backs_off_and_counts_two_attempts(fake_server):
    fake_server.push(FakeResponse(status=429, headers={"retry-after-ms": "150"}), "done")
    t = time.perf_counter()
    reply = client(fake_server).complete(Request("critic", "q"))
    assert reply.text == "done" and reply.attempts == 2
    assert time.perf_counter() - t >= 0.15  # Retry-After honoured
    assert fake_server.count == 2


@pytest.mark.parametrize("status", [500, 502, 503])
def test_server_errors_are_retried(fake_server, status):
    fake_server.push(FakeResponse(status=status), FakeResponse(status=status), "fine")
    assert client(fake_server).complete(Request("s", "q")).attempts == 3


def test_retries_exhausted_raise_transient_error(fake_server):
    fake_server.default = FakeResponse(status=503)
    with pytest.raises(TransientModelError) as e:
        client(fake_server, max_retries=2).complete(Request("s", "q"))
    assert e.value.kind == "server_error" and e.value.attempts == 3
    assert fake_server.count == 3


def test_authentication_error_fails_at_once_with_clear_message(fake_server):
    fake_server.push(FakeResponse(status=401))
    with pytest.raises(ModelCallError, match="authentication failed for model 'openai/fake-vlm'"):
        client(fake_server).complete(Request("s", "q"))
    assert fake_server.count == 1


def test_missing_key_is_named(monkeypatch):
    monkeypatch.delenv("OPENAI_API_KEY")
    with pytest.raises(ModelCallError, match="OPENAI_API_KEY is not set for model 'gpt-4o'"):
        LiteLLMClient("gpt-4o", max_retries=0).complete(Request("s", "q"))


def test_keyless_local_server_works_without_env_key(fake_server, monkeypatch):
    monkeypatch.delenv("OPENAI_API_KEY")
    fake_server.push("local")
    assert client(fake_server).complete(Request("s", "q")).text == "local"


def test_bad_request_is_not_retried(fake_server):
    fake_server.default = FakeResponse(status=400)
    with pytest.raises(ModelCallError, match="rejected the request") as e:
        client(fake_server).complete(Request("s", "q"))
    assert not isinstance(e.value, TransientModelError)
    assert fake_server.count == 1


def test_timeout_retries_then_fails_cleanly(fake_server):
    fake_server.default = FakeResponse(delay=1.0)
    t = time.perf_counter()
    with pytest.raises(TransientModelError, match="timed out") as e:
        client(fake_server, timeout=0.15, max_retries=1).complete(Request("s", "q"))
    assert e.value.kind == "timeout" and e.value.attempts == 2
    assert fake_server.count == 2 and time.perf_counter() - t < 1.5


def test_malformed_http_body_is_a_model_call_error(fake_server):
    fake_server.default = FakeResponse(body="<html>gateway</html>")
    with pytest.raises(ModelCallError):
        client(fake_server, max_retries=1).complete(Request("s", "q"))


def test_invalid_json_is_reasked_with_the_error(fake_server):
    fake_server.push('{"score": "high"}', '{"score": 9}')
    reply = ask_json(client(fake_server), Request("critic", "rate", schema=SCHEMA))
    assert reply.parsed == {"score": 9}
    second = fake_server.requests[1]["messages"]
    assert second[1] == {"role": "assistant", "content": '{"score": "high"}'}
    assert "is not of type 'integer'" in second[2]["content"]


def test_hopeless_replies_end_in_model_output_error_with_raw(fake_server):
    fake_server.default = FakeResponse("I cannot do JSON today.")
    with pytest.raises(ModelOutputError) as e:
        ask_json(client(fake_server), Request("critic", "rate", schema=SCHEMA), max_reasks=1)
    assert e.value.raw == "I cannot do JSON today." and fake_server.count == 2


def test_identical_request_is_served_from_cache(fake_server, tmp_path):
    fake_server.default = FakeResponse('{"score": 1}')
    c = client(fake_server, cache_dir=tmp_path / "cache")
    req = Request("critic", [Message.user("rate", image())], schema=SCHEMA)
    first, second = c.complete(req), c.complete(req)
    assert fake_server.count == 1
    assert second.cached and not first.cached and second.text == first.text
    c.complete(Request("critic", [Message.user("rate", image(1))], schema=SCHEMA))
    assert fake_server.count == 2
    refresh = client(fake_server, cache_dir=tmp_path / "cache", refresh=True)
    assert not refresh.complete(req).cached and fake_server.count == 3
    assert not client(fake_server).complete(req).cached and fake_server.count == 4


def test_cost_is_known_for_known_models_and_unknown_otherwise(fake_server):
    assert client(fake_server, model="openai/gpt-4o").complete(Request("s", "q")).cost > 0
    assert client(fake_server).complete(Request("s", "q")).cost is None


def test_ledger_totals_match_server_and_no_key_is_written(fake_server, tmp_path):
    ledger = Ledger(tmp_path / "run")
    c = RecordingClient(client(fake_server, cache_dir=tmp_path / "cache"), ledger)
    fake_server.push(FakeResponse(status=429, headers={"retry-after-ms": "1"}),
                     f"echo of {KEY}", FakeResponse(status=401))
    fake_server.default = FakeResponse('{"score": 3}')
    req = Request("critic", [Message.user("rate", image())])
    c.complete(req)
    with pytest.raises(ModelCallError):
        c.complete(Request("plan", f"plan with key {KEY}"))
    ask_json(c, Request("critic", "rate", schema=SCHEMA))
    c.complete(req)  # cached
    t = ledger.totals()
    assert t.run.attempts == fake_server.count == 4
    assert (t.run.calls, t.run.cached, t.run.failed, t.run.images) == (4, 1, 1, 2)
    assert t.stages["critic"].calls == 3 and t.stages["plan"].failed == 1
    assert t.run.tokens_in == 22
    for f in tmp_path.rglob("*"):
        if f.is_file():
            assert KEY.encode() not in f.read_bytes(), f
    assert any(f.suffix == ".png" for f in (tmp_path / "run" / "images").iterdir())


def test_concurrent_calls_respect_max_concurrency(fake_server):
    fake_server.default = FakeResponse("ok", delay=0.2)
    c = client(fake_server, max_concurrency=4)

    async def main():
        return await asyncio.gather(*[c.acomplete(Request("s", str(i))) for i in range(8)])

    t = time.perf_counter()
    replies = asyncio.run(main())
    elapsed = time.perf_counter() - t
    assert len(replies) == 8 and fake_server.max_in_flight == 4
    assert 0.38 < elapsed < 1.2  # two waves of four, not eight serial calls


def test_rate_limits_back_off_without_failing_the_batch(fake_server):
    fake_server.push(*[FakeResponse(status=429, headers={"retry-after-ms": "20"})] * 3)
    fake_server.default = FakeResponse("ok")
    c = client(fake_server, max_concurrency=8, max_retries=3)

    async def main():
        return await asyncio.gather(*[c.acomplete(Request("s", str(i))) for i in range(6)])

    replies = asyncio.run(main())
    assert all(r.text == "ok" for r in replies)
    assert sum(r.attempts for r in replies) == fake_server.count == 9


def test_retry_after_parsing_and_key_arguments_refused():
    assert parse_retry_after({"Retry-After": "2"}) == 2.0
    assert parse_retry_after({"retry-after-ms": "5"}) == 0.005
    assert parse_retry_after({"retry-after": "Wed, 21 Oct 2015 07:28:00 GMT"}) == 0.0
    assert parse_retry_after({"retry-after": "soon"}) is None
    assert parse_retry_after(None) is None
    with pytest.raises(CrispError, match="environment variable"):
        LiteLLMClient("gpt-4o", params={"api_key": "x"})
    d = LiteLLMClient("gpt-4o", supports_schema=True, supports_images=True).describe()
    assert json.dumps(d) and "key" not in json.dumps(d).lower()
