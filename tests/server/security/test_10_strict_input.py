"""Finding 10: loose types were stored — ``translation: [true, false, false]`` as
``[1, 0, 0]``, the strings ``"0.01"`` and ``" 0 "`` coerced, ``stats.duration_s: "5"``
accepted — and one waypoint, or 200 identical ones, made a demonstration."""

from __future__ import annotations

from typing import Any

import pytest
import sqlalchemy as sa
from fastapi.testclient import TestClient

from server.config import Settings
from tests.server.helpers import (
    demonstration_body,
    enter,
    good_waypoints,
    invite_entry,
    row_counts,
)


def _with(index: int, **change: Any) -> list[dict[str, Any]]:
    waypoints = good_waypoints()
    waypoints[index] = {**waypoints[index], **change}
    return waypoints


LOOSE: list[tuple[str, dict[str, Any], str]] = [
    ("booleans", {"waypoints": _with(0, translation=[True, False, False])}, "translation"),
    ("a number as a string", {"waypoints": _with(1, translation=["0.01", 0, 0])}, "translation"),
    ("padded string", {"waypoints": _with(2, rotation=[" 0 ", 0, 0, 1])}, "rotation"),
    ("duration as a string", {"stats": {"duration_s": "5", "edit_count": 1}}, "duration_s"),
    ("count as a float", {"stats": {"duration_s": 5, "edit_count": 1.5}}, "edit_count"),
    ("count as a boolean", {"stats": {"duration_s": 5, "edit_count": True}}, "edit_count"),
    ("one waypoint", {"waypoints": good_waypoints()[:1]}, "waypoints"),
    ("200 identical waypoints", {"waypoints": [good_waypoints()[0]] * 200}, "distinct"),
]


@pytest.mark.parametrize(("case", "change", "names"), LOOSE, ids=[c[0] for c in LOOSE])
def test_loose_types_and_degenerate_trajectories_are_refused(
    case: str,
    change: dict[str, Any],
    names: str,
    client: TestClient,
    settings: Settings,
    engine: sa.Engine,
) -> None:
    headers, session = enter(client, invite_entry(settings, participant="strict"))
    before = row_counts(engine)
    response = client.post(
        f"/api/v1/assignments/{session['assignments'][0]['id']}/demonstration",
        json=demonstration_body("strict-key-0001", **change),
        headers=headers,
    )
    assert response.status_code == 422, (case, response.text)
    assert names in response.text
    assert row_counts(engine) == before


def test_whole_numbers_for_coordinates_are_still_numbers(
    client: TestClient, settings: Settings
) -> None:
    headers, session = enter(client, invite_entry(settings, participant="ints"))
    waypoints = _with(0, translation=[0, 0, 1])
    response = client.post(
        f"/api/v1/assignments/{session['assignments'][0]['id']}/demonstration",
        json=demonstration_body("ints-key-00001", waypoints=waypoints),
        headers=headers,
    )
    assert response.status_code == 201
    assert response.json()["waypoints"][0]["translation"] == [0.0, 0.0, 1.0]
