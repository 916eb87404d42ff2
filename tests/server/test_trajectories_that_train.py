"""One definition of a trajectory that trains: what the server accepts, a model learns
from; and a stored demonstration it cannot learn from is left out of a retrain, named
with its reason, instead of failing the job."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import sqlalchemy as sa
from hypothesis import HealthCheck, given
from hypothesis import settings as hypothesis_settings
from hypothesis import strategies as st
from sqlalchemy.orm import Session

from robobarista_core.learning.features import FeatureConfig, training_problem, trajectory_features
from robobarista_core.trajectory import GripperState
from server import models
from server.blobstore import BlobStore
from server.config import Settings
from server.db import make_session_factory
from server.errors import InvalidInputError
from server.schemas import WaypointIn
from server.services import retraining
from server.services.demonstrations import validate_waypoints
from server.services.jobs import get_job
from server.services.payloads import GRIPPER_NAMES
from server.services.quality import QualityCache, task_quality
from server.services.training_data import current_training_set
from server.services.trajectories import trajectory_from_rows, trajectory_rows
from server.worker import Worker
from tests.server.conftest import make_settings

Q = [0.0, 0.0, 0.0, 1.0]
#: The submission that stopped every retrain: open, open, open, holding, ..., open, with
#: the rotation written as q and as -q (the same rotation) while the gripper holds.
REPORTED = [
    {"gripper": "open", "translation": [0.0, 0.0, 0.20], "rotation": Q},
    {"gripper": "open", "translation": [0.0, 0.0, 0.08], "rotation": Q},
    {"gripper": "open", "translation": [0.0, 0.0, 0.02], "rotation": Q},
    {"gripper": "holding", "translation": [0.0, 0.0, 0.02], "rotation": Q},
    {"gripper": "holding", "translation": [0.0, 0.0, 0.02], "rotation": [0.0, 0.0, 0.0, -1.0]},
    {"gripper": "open", "translation": [0.0, 0.0, 0.02], "rotation": [0.0, 0.0, 0.0, -1.0]},
    {"gripper": "open", "translation": [0.0, 0.0, 0.15], "rotation": Q},
]

_coordinate = st.floats(min_value=-0.4, max_value=0.4, allow_nan=False)
_quaternion = st.tuples(*[st.floats(min_value=-1, max_value=1)] * 4).filter(
    lambda q: sum(v * v for v in q) > 0.05
)


@st.composite
def editor_waypoints(draw: st.DrawFn) -> list[dict[str, Any]]:
    """What the editor can send: any states in any order, poses in the workspace, a pose
    often repeated (a state toggled in place), rotations written as q or -q."""
    waypoints: list[dict[str, Any]] = []
    for _ in range(draw(st.integers(min_value=2, max_value=12))):
        gripper = draw(st.sampled_from(GRIPPER_NAMES))
        repeat: bool = draw(st.booleans())
        if waypoints and repeat:
            previous = waypoints[-1]
            sign = draw(st.sampled_from([1.0, -1.0]))
            translation = list(previous["translation"])
            rotation = [sign * v for v in previous["rotation"]]
        else:
            translation = [draw(_coordinate) for _ in range(3)]
            q = draw(_quaternion)
            norm = math.sqrt(sum(v * v for v in q))
            rotation = [v / norm for v in q]
        waypoints.append({"gripper": gripper, "translation": translation, "rotation": rotation})
    return waypoints


@hypothesis_settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(editor_waypoints())
def test_every_trajectory_the_server_accepts_trains(waypoints: list[dict[str, Any]]) -> None:
    settings = Settings(data_dir=Path("unused"))
    try:
        trajectory = validate_waypoints(
            settings=settings, waypoints=[WaypointIn.model_validate(w) for w in waypoints]
        )
    except InvalidInputError as error:
        # Only what the editor's own limits and checks refuse.
        assert all("distinct waypoints" in e.msg for e in error.errors), error.errors
        return
    stored = trajectory_from_rows(trajectory_rows(trajectory))  # as training reads it back
    assert training_problem(stored) is None
    assert trajectory_features(stored, FeatureConfig()).shape == (FeatureConfig().trajectory_dim,)


def test_the_reported_pattern_is_accepted_and_trains() -> None:
    settings = Settings(data_dir=Path("unused"))
    trajectory = validate_waypoints(
        settings=settings, waypoints=[WaypointIn.model_validate(w) for w in REPORTED]
    )
    assert [GripperState(int(g)).name for g in trajectory.gripper_sequence] == [
        "OPEN",
        "HOLDING",
        "OPEN",
    ]
    assert training_problem(trajectory) is None


def _break(db: Session) -> models.CrowdDemonstration:
    """An accepted demonstration stored before the server checked what trains: the
    gripper closes while the pose moves (the core cannot read it back)."""
    demo = db.scalars(
        sa.select(models.CrowdDemonstration)
        .where(models.CrowdDemonstration.review == "accepted")
        .order_by(models.CrowdDemonstration.id)
    ).first()
    assert demo is not None
    demo.waypoints = [[0, 0.0, 0.0, 0.1, *Q], [1, 0.0, 0.0, 0.02, *Q], [1, 0.02, 0.0, 0.0, *Q]]
    db.commit()
    return demo


def test_a_demonstration_that_cannot_train_is_left_out_and_named(
    db: Session, blobs: BlobStore
) -> None:
    broken = _break(db)
    training = current_training_set(db=db, blobs=blobs, model_name="similarity-weights")
    (skipped,) = training.record["skipped"]
    assert skipped["demonstration"] == broken.id and skipped["source"] == "crowd"
    assert "cannot be read" in skipped["reason"] and "while the pose moves" in skipped["reason"]
    assert broken.id not in training.record["crowd_ids"]
    uuids = {d.uuid for t in training.dataset.tasks() for d in t.crowd}
    assert broken.uuid not in uuids and len(uuids) == training.record["crowd_demonstrations"]


def test_the_review_of_that_demonstration_says_why(
    db: Session, blobs: BlobStore, settings: Settings
) -> None:
    broken = _break(db)
    assert broken.step_id is not None
    detail = task_quality(
        db=db, blobs=blobs, settings=settings, cache=QualityCache(), step_id=broken.step_id
    )
    problems = {d.id: d.training_problem for d in detail.demonstrations}
    assert "while the pose moves" in (problems.pop(broken.id) or "")
    assert set(problems.values()) == {None}


def test_a_retrain_skips_the_row_and_succeeds(
    db: Session, engine: sa.Engine, tmp_path: Path, db_url: str, blob_dir: Path
) -> None:
    settings = make_settings(
        tmp_path, db_url, blob_dir, retrain_model="similarity-weights", retrain_preset="quick"
    )
    broken = _break(db)
    job = retraining.enqueue_retrain(db=db, settings=settings, trigger="test").job
    lines: list[str] = []
    Worker(settings, "w", sessions=make_session_factory(engine), log=lines.append).run(once=True)
    job = get_job(db=db, job_id=job.id)
    assert job.status == "succeeded", job.error
    assert job.result is not None
    (skipped,) = job.result["skipped"]
    assert skipped["demonstration"] == broken.id and "while the pose moves" in skipped["reason"]
    assert any(f"crowd demonstration {broken.id} left out" in line for line in lines)
