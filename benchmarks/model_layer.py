"""Benchmark of the model layer against the fake OpenAI-compatible server.

1. Concurrency: 100 requests at 0.5 s server latency, serial ``complete`` calls vs
   ``acomplete`` with ``max_concurrency=8``. Goal: concurrent / serial <= 0.2.
2. Per-call overhead at zero server latency with a 480x360 PNG: a bare
   ``litellm.completion`` (pre-built data URI) vs the whole crisp path (PNG encode,
   hash, cache lookup and write, ledger line + image file, parse and validate).
   Goal: crisp / bare <= 2.

Run: ``/work/venv/bin/python benchmarks/model_layer.py [--quick]``; writes
``benchmarks/results/model_layer.json``.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from fake_openai import FakeOpenAI, FakeResponse  # noqa: E402

from crisp.backends.images import encode_png, png_data_uri  # noqa: E402
from crisp.backends.litellm import LiteLLMClient  # noqa: E402
from crisp.backends.litellm_wire import import_litellm  # noqa: E402
from crisp.backends.recording import RecordingClient  # noqa: E402
from crisp.backends.structured import ask_json  # noqa: E402
from crisp.backends.vlm import Message, Request  # noqa: E402
from crisp.ledger import Ledger  # noqa: E402

SCHEMA = {"type": "object", "properties": {"score": {"type": "integer"}}, "required": ["score"]}


def frame(h: int = 360, w: int = 480, noisy: bool = False) -> np.ndarray:
    """A synthetic render-like RGB frame: shaded floor, sky gradient, a few shapes
    (noise-free like a MuJoCo render unless ``noisy``)."""
    import cv2

    img = np.zeros((h, w, 3), np.uint8)
    img[:, :, 2] = np.linspace(200, 120, h, dtype=np.uint8)[:, None]
    img[:, :, 1] = np.linspace(180, 90, h, dtype=np.uint8)[:, None]
    img[h // 2 :, :, :] = np.linspace(90, 160, h - h // 2, dtype=np.uint8)[:, None, None]
    cv2.rectangle(img, (180, 120), (300, 300), (200, 60, 40), -1)
    cv2.circle(img, (240, 90), 35, (230, 200, 170), -1)
    cv2.line(img, (300, 150), (380, 100), (200, 60, 40), 12, cv2.LINE_AA)
    if noisy:  # worst case for PNG: per-pixel noise defeats run-length coding
        noise = np.random.default_rng(0).integers(-6, 7, img.shape)
        img = np.clip(img.astype(int) + noise, 0, 255).astype(np.uint8)
    return img


def bench_concurrency(server: FakeOpenAI, n: int, latency: float) -> dict:
    server.default = FakeResponse("ok", delay=latency)
    serial_client = LiteLLMClient("openai/fake-vlm", api_base=server.url, max_concurrency=8)
    t = time.perf_counter()
    for i in range(n):
        serial_client.complete(Request("bench", f"serial {i}"))
    serial = time.perf_counter() - t

    client = LiteLLMClient("openai/fake-vlm", api_base=server.url, max_concurrency=8)

    async def run() -> None:
        await asyncio.gather(*[client.acomplete(Request("bench", f"conc {i}")) for i in range(n)])

    t = time.perf_counter()
    asyncio.run(run())
    concurrent = time.perf_counter() - t
    return {
        "requests": n,
        "server_latency_s": latency,
        "max_concurrency": 8,
        "serial_s": round(serial, 3),
        "concurrent_s": round(concurrent, 3),
        "ratio": round(concurrent / serial, 4),
        "goal_ratio_max": 0.2,
        "met": concurrent / serial <= 0.2,
    }


def bench_overhead(server: FakeOpenAI, n: int, noisy: bool = False) -> dict:
    server.default = FakeResponse('{"score": 7}')
    litellm = import_litellm()
    img = frame(noisy=noisy)
    png = encode_png(img)
    uri = png_data_uri(png)

    def bare(i: int) -> None:
        resp = litellm.completion(
            model="openai/fake-vlm", api_base=server.url, temperature=0.0,
            num_retries=0, max_retries=0, timeout=30,
            messages=[{"role": "user", "content": [
                {"type": "text", "text": f"rate {i}"},
                {"type": "image_url", "image_url": {"url": uri, "detail": "auto"}},
            ]}],
        )
        assert resp.choices[0].message.content

    with tempfile.TemporaryDirectory() as tmp:
        client = RecordingClient(
            LiteLLMClient("openai/fake-vlm", api_base=server.url, cache_dir=Path(tmp, "cache")),
            Ledger(Path(tmp, "run")),
        )

        def crisp(i: int) -> None:
            req = Request("bench", [Message.user(f"rate {i}", img)], schema=SCHEMA)
            assert ask_json(client, req).parsed == {"score": 7}

        for i in range(5):  # warm up connections and imports
            bare(-1 - i)
            crisp(-1 - i)
        bare_ms, crisp_ms = [], []
        for i in range(n):  # interleaved so both see the same machine state
            t = time.perf_counter()
            bare(i)
            bare_ms.append((time.perf_counter() - t) * 1000)
            t = time.perf_counter()
            crisp(i)
            crisp_ms.append((time.perf_counter() - t) * 1000)
        lines = Path(tmp, "run", "ledger.jsonl").read_text().count("\n")
    b, c = statistics.median(bare_ms), statistics.median(crisp_ms)
    return {
        "calls_each": n,
        "image": "480x360 RGB" + (" with per-pixel noise" if noisy else " (render-like)"),
        "png_bytes": len(png),
        "bare_litellm_ms_median": round(b, 2),
        "crisp_path_ms_median": round(c, 2),
        "bare_litellm_ms_p90": round(statistics.quantiles(bare_ms, n=10)[-1], 2),
        "crisp_path_ms_p90": round(statistics.quantiles(crisp_ms, n=10)[-1], 2),
        "ratio": round(c / b, 3),
        "goal_ratio_max": 2.0,
        "met": c / b <= 2.0,
        "ledger_lines": lines,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="20 requests, for a smoke run")
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "model_layer.json"))
    args = parser.parse_args()
    os.environ.setdefault("OPENAI_API_KEY", "sk-bench-not-a-real-key")
    server = FakeOpenAI().start()
    try:
        overhead = bench_overhead(server, 20 if args.quick else 100)
        print("per-call overhead:", json.dumps(overhead))
        noisy = bench_overhead(server, 20 if args.quick else 100, noisy=True)
        print("per-call overhead, noisy image:", json.dumps(noisy))
        conc = bench_concurrency(server, 20 if args.quick else 100, 0.5)
        print("concurrency:", json.dumps(conc))
    finally:
        server.stop()
    result = {
        "benchmark": "model_layer",
        "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "python": platform.python_version(),
        "litellm": __import__("importlib.metadata").metadata.version("litellm"),
        "machine": platform.machine(),
        "cpus": os.cpu_count(),
        "quick": args.quick,
        "concurrency": conc,
        "per_call_overhead": overhead,
        "per_call_overhead_noisy_image": noisy,
    }
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2) + "\n")
    print("wrote", out)


if __name__ == "__main__":
    main()
