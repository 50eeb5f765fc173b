import asyncio
import hashlib

import numpy as np
import pytest

from crisp.backends.images import encode_png, png_data_uri
from crisp.backends.vlm import ImagePart, Message, Reply, Request, TextPart, VLMClient
from crisp.errors import CrispError


def _img(seed=0):
    return np.random.default_rng(seed).integers(0, 255, (12, 16, 3), dtype=np.uint8)


def test_image_hash_is_sha256_of_png_and_same_for_array_and_bytes():
    arr = _img()
    part = ImagePart(arr)
    assert part.sha256 == hashlib.sha256(part.png).hexdigest()
    assert ImagePart(part.png) == part
    assert ImagePart(_img(1)) != part


def test_png_roundtrip_keeps_rgb_order():
    import cv2

    arr = np.zeros((4, 4, 3), np.uint8)
    arr[..., 0] = 255  # pure red in RGB
    back = cv2.imdecode(np.frombuffer(encode_png(arr), np.uint8), cv2.IMREAD_COLOR)
    assert back[0, 0].tolist() == [0, 0, 255]  # OpenCV decodes to BGR
    assert png_data_uri(b"\x89PNG\r\n\x1a\nxx").startswith("data:image/png;base64,iVBORw0KGg")


@pytest.mark.parametrize(
    "shape", [(7, 5), (7, 5, 1), (7, 5, 3), (7, 5, 4), (1, 1, 3), (64, 300, 3)]
)
def test_png_encoder_roundtrips_exactly(shape):
    import cv2

    arr = np.random.default_rng(3).integers(0, 256, shape, dtype=np.uint8)
    back = cv2.imdecode(np.frombuffer(encode_png(arr), np.uint8), cv2.IMREAD_UNCHANGED)
    if len(shape) == 3 and shape[2] == 3:
        back = cv2.cvtColor(back, cv2.COLOR_BGR2RGB)
    elif len(shape) == 3 and shape[2] == 4:
        back = cv2.cvtColor(back, cv2.COLOR_BGRA2RGBA)
    assert back.reshape(shape).tolist() == arr.tolist()


@pytest.mark.parametrize(
    "bad", [b"GIF89a", np.zeros((4, 4), np.float32), np.zeros((2, 2, 5), np.uint8), 3]
)
def test_bad_images_are_rejected_with_a_clear_error(bad):
    with pytest.raises(CrispError, match="PNG|uint8|image"):
        ImagePart(bad)


def test_message_parts_and_views():
    arr = _img()
    m = Message.user("look", arr, "and rate")
    assert [type(p) for p in m.parts] == [TextPart, ImagePart, TextPart]
    assert m.text == "look\nand rate"
    d = m.to_dict()
    assert d["parts"][1] == {"image": ImagePart(arr).sha256}
    assert Message("user", arr).images[0].sha256 == ImagePart(arr).sha256
    with pytest.raises(ValueError):
        Message("robot", "hi")


def test_request_validation_and_views():
    r = Request("critic", [Message.system("be terse"), Message.user("q", _img())])
    assert r.image_hashes == [ImagePart(_img()).sha256]
    assert r.to_dict()["messages"][1]["parts"][1]["image"] == r.image_hashes[0]
    assert Request("x", "hi").messages == (Message("user", "hi"),)
    assert len(r.with_messages(Message.assistant("a")).messages) == 3
    with pytest.raises(CrispError, match="at least one message"):
        Request("x", [])
    with pytest.raises(ValueError):
        Request("", "hi")
    with pytest.raises(CrispError, match="schema"):
        Request("x", "hi", schema="object")


def test_reply_json_roundtrip_and_unknown_cost():
    r = Reply("t", model="m", cost=None, tokens_in=3)
    d = r.to_dict()
    assert d["cost"] == "unknown"
    assert Reply.from_dict(d) == r
    assert Reply.from_dict({**d, "cost": 0.25}).cost == 0.25


def test_default_acomplete_runs_complete():
    class Echo(VLMClient):
        def complete(self, request):
            return Reply(request.messages[-1].text.upper(), model="echo")

    assert asyncio.run(Echo().acomplete(Request("x", "hi"))).text == "HI"
    assert Echo().supports_images and not Echo().supports_schema
