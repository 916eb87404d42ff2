"""The submission checks' nearest-point search (a k-d tree cached per part's points):
exact, and never stale when a part's points change."""

from __future__ import annotations

import math

import numpy as np
import sqlalchemy as sa
from fastapi.testclient import TestClient
from scipy.spatial import cKDTree

from robobarista_core.interpolation import smooth
from server import models
from server.blobstore import BlobStore
from server.config import Settings
from server.pointcloud import decode_array, encode_array
from server.services.demonstrations import closest_approach
from server.services.payloads import part_points_tree
from tests.core.examples import random_trajectory
from tests.server.helpers import checks_of, demonstration_body, enter, prolific_entry, reaching


def test_closest_approach_is_the_brute_force_nearest_distance() -> None:
    rng = np.random.default_rng(7)
    for _ in range(20):
        trajectory = random_trajectory(rng)
        points = rng.uniform(-0.3, 0.3, size=(int(rng.integers(1, 3000)), 3))
        path = smooth(trajectory).translations
        brute = float(np.sqrt(((path[:, None, :] - points[None, :, :]) ** 2).sum(-1).min()))
        assert math.isclose(closest_approach(trajectory, cKDTree(points)), brute, abs_tol=1e-12)
    assert closest_approach(trajectory, cKDTree(np.zeros((0, 3)))) == math.inf


def test_part_points_tree_follows_the_blob_of_the_points(blobs: BlobStore) -> None:
    first = np.round(np.random.default_rng(1).uniform(-0.1, 0.1, (500, 3)), 4)
    moved = first + 0.5
    a, b = blobs.put(encode_array(first)), blobs.put(encode_array(moved))
    tree_a = part_points_tree(blobs, a, 4000)
    assert part_points_tree(blobs, a, 4000) is tree_a  # built once
    assert np.allclose(tree_a.data, first, atol=1e-9)
    assert np.allclose(part_points_tree(blobs, b, 4000).data, moved, atol=1e-4)


def test_a_submission_checks_the_parts_current_points(
    client: TestClient, settings: Settings, engine: sa.Engine, blobs: BlobStore
) -> None:
    """The tree of the part's points is cached; the part's points change (a new blob, as
    relabelling its supervoxels makes): the next submission is checked against the new
    points, not the cached tree of the old ones."""
    headers, session = enter(client, prolific_entry(session="S-TREE"))
    tutorial = session["assignments"][0]
    done = client.post(
        f"/api/v1/assignments/{tutorial['id']}/demonstration",
        json=demonstration_body("tree-tutorial-key"),
        headers=headers,
    )
    assert done.status_code == 201, done.text
    task = session["assignments"][1]
    points = client.get(f"/api/v1/assignments/{task['id']}", headers=headers).json()["part"][
        "points"
    ]
    with engine.begin() as connection:
        part_id, old_hash = connection.execute(
            sa.select(models.Part.id, models.Part.points_hash)
            .join(models.ManualStep, models.ManualStep.part_id == models.Part.id)
            .join(models.Assignment, models.Assignment.step_id == models.ManualStep.id)
            .where(models.Assignment.id == task["id"])
        ).one()
        old_tree = part_points_tree(blobs, old_hash, settings.part_max_points)  # cached now
        assert old_tree.query(points[0])[0] < 1e-9
        shifted = np.asarray(decode_array(blobs.get(old_hash)), dtype=np.float64) + [0, 0, 0.5]
        connection.execute(
            sa.update(models.Part)
            .where(models.Part.id == part_id)
            .values(points_hash=blobs.put(encode_array(shifted)))
        )
    response = client.post(
        f"/api/v1/assignments/{task['id']}/demonstration",
        json=demonstration_body("tree-task-key", waypoints=reaching(points[0])),
        headers=headers,
    )
    assert response.status_code == 201, response.text
    assert response.json()["warnings"] == ["far_from_part"]
    assert checks_of(engine, task["id"])["min_distance_to_part_m"] > settings.near_part_m
