"""Every operation of the OpenAPI schema, fed junk, answers below 500.

A cheap stand-in for a schemathesis run (which is not wired yet): path ids of every
shape, bodies of every JSON type, with and without a worker token.
"""

from __future__ import annotations

import itertools
import re
from typing import Any

from fastapi.testclient import TestClient

from server.config import Settings
from tests.server.helpers import enter, invite_entry

PATH_VALUES = ["0", "abc", "99999999999999999999", "%2e%2e"]
BODIES: list[Any] = [None, {}, [], "text", {"marketplace": "invite"}]


def test_openapi_operations_never_answer_5xx(client: TestClient, settings: Settings) -> None:
    schema = client.get("/api/v1/openapi.json")
    assert schema.status_code == 200
    worker_headers, _ = enter(client, invite_entry(settings))
    failures = []
    for path, operations in schema.json()["paths"].items():
        for method in operations:
            params = re.findall(r"{(\w+)}", path)
            for value, body, headers in itertools.product(
                PATH_VALUES if params else [""], BODIES, [{}, worker_headers]
            ):
                url = re.sub(r"{\w+}", value, path)
                response = client.request(
                    method.upper(), url, json=body, headers=headers, params={"lod": value}
                )
                if response.status_code >= 500:
                    failures.append((method, url, body, response.status_code))
    assert not failures, failures[:5]
