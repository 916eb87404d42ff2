"""msgspec decodes the prediction routes' JSON bodies: to the very values the standard
library gives, or the standard library's error."""

from __future__ import annotations

import json
import math
from typing import Any

import pytest

from server.api.json_body import FastJSONRequest

BODIES = [
    b'{"points": [[0.1, -2, 3e-3], [1, 2, 3]], "instruction": "push", "k": 2}',
    b'{"a": 1, "a": 2}',  # duplicate keys: the last one
    b"[NaN, Infinity, -Infinity]",  # msgspec refuses these; the standard library reads them
    b"[1e400, -1e400]",  # out of a float's range: infinities
    b"[" + b"9" * 400 + b"]",  # an integer beyond 64 bits
    b'"\\ud800"',  # a lone surrogate
    '{"instruction": "pousser à fond"}'.encode("utf-16"),  # UTF-16 with its BOM
    b" \n[true, false, null, -0, 0.5]\t",
]


def _decoded(body: bytes) -> Any:
    """``request.json()`` driven by hand: the whole body is there at once, so it never
    waits, and needs no event loop (this thread may hold one of its own, e.g.
    Playwright's while an end-to-end test's browser lives)."""

    async def receive() -> dict[str, Any]:
        return {"type": "http.request", "body": body, "more_body": False}

    request = FastJSONRequest({"type": "http", "method": "POST", "headers": []}, receive)
    decoding = request.json()
    try:
        decoding.send(None)
    except StopIteration as done:
        return done.value
    decoding.close()
    raise AssertionError("decoding a body that is all there waited")


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return (math.isnan(a) and math.isnan(b)) or a == b
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    return type(a) is type(b) and a == b


@pytest.mark.parametrize("body", BODIES)
def test_bodies_decode_to_what_the_standard_library_gives(body: bytes) -> None:
    assert _same(_decoded(body), json.loads(body))


@pytest.mark.parametrize("body", [b'{"points": [[0, 0, 0]', b"", b"{'a': 1}", b"[1,]"])
def test_invalid_json_raises_the_standard_librarys_error(body: bytes) -> None:
    with pytest.raises(json.JSONDecodeError) as raised:
        _decoded(body)
    with pytest.raises(json.JSONDecodeError) as expected:
        json.loads(body)
    assert (raised.value.msg, raised.value.pos) == (expected.value.msg, expected.value.pos)
