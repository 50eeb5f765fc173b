import json

import numpy as np

from crisp.backends.vlm import Message, Reply, Request
from crisp.cache import ReplyCache, cache_key
from crisp.fileio import write_bytes_atomic


def _req(text="q", img_seed=1, **kw):
    img = np.full((5, 5, 3), img_seed, np.uint8)
    return Request("critic", [Message.user(text, img)], **kw)


def test_key_depends_on_what_determines_the_answer():
    base = cache_key("m", _req(), 0.0)
    assert base == cache_key("m", _req(), 0.0)
    assert base != cache_key("m2", _req(), 0.0)
    assert base != cache_key("m", _req(), 0.7)
    assert base != cache_key("m", _req("other"), 0.0)
    assert base != cache_key("m", _req(img_seed=2), 0.0)
    assert base != cache_key("m", _req(schema={"type": "object"}), 0.0)
    assert base != cache_key("m", _req(max_tokens=5), 0.0)
    assert base != cache_key("m", _req(), 0.0, detail="low")


def test_key_uses_image_content_hash_not_encoding():
    arr = np.full((5, 5, 3), 1, np.uint8)
    from crisp.backends.vlm import ImagePart

    png = ImagePart(arr).png
    a = cache_key("m", Request("s", [Message.user("q", arr)]), 0.0)
    b = cache_key("m", Request("s", [Message.user("q", png)]), 0.0)
    assert a == b


def test_put_get_and_scrub(tmp_path, monkeypatch):
    monkeypatch.setenv("OPENAI_API_KEY", "sk-secretsecret123")
    cache = ReplyCache(tmp_path)
    key = cache_key("m", _req(), 0.0)
    assert cache.get(key) is None
    cache.put(key, Reply("says sk-secretsecret123", model="m", cost=0.5, attempts=3), stage="c")
    hit = cache.get(key)
    assert hit.cached and hit.attempts == 0 and hit.cost == 0.0 and hit.model == "m"
    assert "sk-secretsecret123" not in cache.path(key).read_text()
    assert not list(tmp_path.rglob("*.tmp"))


def test_refresh_and_corrupt_entries(tmp_path):
    key = "c" * 64
    ReplyCache(tmp_path).put(key, Reply("old"))
    refresh = ReplyCache(tmp_path, read=False)
    assert refresh.get(key) is None
    refresh.put(key, Reply("new"))
    assert ReplyCache(tmp_path).get(key).text == "new"
    ReplyCache(tmp_path).path(key).write_text("{broken")
    assert ReplyCache(tmp_path).get(key) is None
    ReplyCache(tmp_path, write=False).put("d" * 64, Reply("x"))
    assert not ReplyCache(tmp_path).path("d" * 64).exists()


def test_atomic_write_replaces_whole_file(tmp_path):
    p = tmp_path / "sub" / "f.json"
    write_bytes_atomic(p, b'{"a": 1}')
    write_bytes_atomic(p, b'{"a": 2}', durable=False)
    assert json.loads(p.read_text()) == {"a": 2}
    assert [x.name for x in p.parent.iterdir()] == ["f.json"]
