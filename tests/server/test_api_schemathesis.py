"""schemathesis against the OpenAPI schema: generated requests never answer 5xx.

Requests carry a worker token (a session is opened first) so that they reach the
validation of bodies and ids, not only the 401 of a missing token. schemathesis's
pytest plugin is not used (it does not load with this pytest); each operation's
hypothesis strategy is driven directly.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from typing import Any

import schemathesis
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, given
from hypothesis import settings as hypothesis_settings
from schemathesis.core.result import Ok

from server.config import Settings
from server.main import create_app
from server.services.admins import ensure_first_admin
from tests.server.helpers import enter, invite_entry

EXAMPLES_PER_OPERATION = 10


def run_operations(
    app: Any, headers: dict[str, str], wanted: Callable[[str], bool] = lambda _path: True
) -> tuple[list[tuple[str, str, int, str]], Counter[int], int]:
    """Every operation whose path is ``wanted``, fed generated requests with ``headers``:
    the 5xx answers (method, path, status, body), the count of each status, operations."""
    schema = schemathesis.openapi.from_asgi("/api/v1/openapi.json", app)
    failures: list[tuple[str, str, int, str]] = []
    statuses: Counter[int] = Counter()
    operations = []
    for result in schema.get_all_operations():
        assert isinstance(result, Ok), f"schemathesis cannot read an operation: {result}"
        if wanted(result.ok().path):
            operations.append(result.ok())
    for operation in operations:

        @given(case=operation.as_strategy())
        @hypothesis_settings(
            max_examples=EXAMPLES_PER_OPERATION,
            deadline=None,
            database=None,
            suppress_health_check=list(HealthCheck),
        )
        def check(case: Any) -> None:
            response = case.call(headers=headers)
            statuses[response.status_code] += 1
            if response.status_code >= 500:
                failures.append(
                    (case.method, case.formatted_path, response.status_code, response.text[:200])
                )

        check()
    return failures, statuses, len(operations)


def test_api_never_answers_5xx(settings: Settings) -> None:
    app = create_app(settings)
    with TestClient(app) as client:
        headers, _ = enter(client, invite_entry(settings))
    failures, statuses, operations = run_operations(app, headers)
    app.state.engine.dispose()
    assert operations >= 10
    assert not failures, failures[:5]
    # The generated requests got past authentication to validation and to success.
    assert statuses[200] and statuses[422] and sum(statuses.values()) > 100, statuses


def test_admin_api_never_answers_5xx(settings: Settings) -> None:
    """The same with an owner's token, over the admin operations: generated bodies, ids
    and files reach the services (uploads, parts, manuals, folds, reviews, accounts)."""
    app = create_app(settings)
    with TestClient(app) as client, app.state.session_factory() as db:
        ensure_first_admin(db=db, settings=settings)
        assert settings.first_admin_password is not None
        token = client.post(
            "/api/v1/admin/login",
            json={
                "username": "admin",
                "password": settings.first_admin_password.get_secret_value(),
            },
        ).json()["access_token"]
    headers = {"Authorization": f"Bearer {token}"}
    # not sign-in nor sign-out: signing out would revoke the token for every later case
    failures, statuses, operations = run_operations(
        app,
        headers,
        lambda path: path.startswith("/api/v1/admin") and not path.endswith(("/login", "/logout")),
    )
    app.state.engine.dispose()
    assert operations >= 30
    assert not failures, failures[:5]
    assert statuses[200] and statuses[422] and statuses[404], statuses
