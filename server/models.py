"""The database tables (SQLAlchemy 2, typed ``Mapped[...]``).

Geometry lives in the blob store, addressed by SHA-256: a scene's world-frame points
(``.npy`` float64 (N, 3)) and colours (uint8 (N, 3)); a part's indices into its scene
(int64 (K,)) and its exact part-frame points, so that an export gives back the imported
dataset bit for bit. Trajectories are JSON lists of ``[g, tx, ty, tz, qx, qy, qz, qw]``
rows in the part frame (metres, unit quaternions; g: 0 open, 1 closed, 2 holding).
"""

from __future__ import annotations

import datetime as dt
from typing import Any, ClassVar

from sqlalchemy import (
    JSON,
    Boolean,
    DateTime,
    Float,
    ForeignKey,
    Index,
    Integer,
    MetaData,
    String,
    Text,
    UniqueConstraint,
    func,
    text,
)
from sqlalchemy import false as sa_false
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column, relationship

NAMING = {
    "ix": "ix_%(column_0_label)s",
    "uq": "uq_%(table_name)s_%(column_0_N_name)s",
    "ck": "ck_%(table_name)s_%(constraint_name)s",
    "fk": "fk_%(table_name)s_%(column_0_name)s_%(referred_table_name)s",
    "pk": "pk_%(table_name)s",
}

Hash = String(64)


def utcnow() -> dt.datetime:
    return dt.datetime.now(dt.UTC)


class Base(DeclarativeBase):
    metadata = MetaData(naming_convention=NAMING)
    type_annotation_map: ClassVar[dict[Any, Any]] = {dict[str, Any]: JSON, list[Any]: JSON}


class Timestamped:
    created_at: Mapped[dt.datetime] = mapped_column(
        DateTime(timezone=True), default=utcnow, server_default=func.now()
    )


class Fold(Base):
    """A cross-validation fold (1..5); objects of one fold never seed another's."""

    __tablename__ = "folds"
    id: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=False)


class Scene(Timestamped, Base):
    """A world-frame point cloud: ``points_hash`` (N, 3) float64, ``colours_hash`` or None.

    An uploaded scan keeps its points as read (``sensor_points_hash``, the file's frame)
    and ``world_from_sensor`` (4, 4), the rigid transform of its support ``plane`` that
    makes the world frame z up; ``points_hash`` is the scan in the world frame. Imported
    scenes are in the world frame already (no sensor points, no plane). Supervoxels:
    ``supervoxels_hash`` (N,) int64 the supervoxel of each point, ``supervoxel_edges_hash``
    (E, 2) int64 the adjacent pairs, written by the segmentation job. An upload records
    who made it (``uploaded_by``, for the per-admin quota), the bytes its blobs took
    (``stored_bytes``) and, when the file held more points than ``max_scene_points``,
    how many (``downsampled_from``: the scene is a uniform subset of them).
    """

    __tablename__ = "scenes"
    id: Mapped[int] = mapped_column(primary_key=True)
    points_hash: Mapped[str] = mapped_column(Hash)
    colours_hash: Mapped[str | None] = mapped_column(Hash)
    n_points: Mapped[int]
    source_name: Mapped[str | None] = mapped_column(String(300))
    source_format: Mapped[str | None] = mapped_column(String(40))
    #: Invalid points (NaN, infinite) of the file, dropped when it was read.
    dropped_points: Mapped[int] = mapped_column(default=0, server_default="0")
    #: (width, height) of an organized frame, else None.
    organized_shape: Mapped[list[Any] | None] = mapped_column(JSON)
    sensor_points_hash: Mapped[str | None] = mapped_column(Hash)
    world_from_sensor: Mapped[list[Any] | None] = mapped_column(JSON)
    #: {coefficients: (a, b, c, d) in the sensor frame, normal up; inliers; orientation}.
    plane: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    supervoxels_hash: Mapped[str | None] = mapped_column(Hash)
    supervoxel_edges_hash: Mapped[str | None] = mapped_column(Hash)
    n_supervoxels: Mapped[int | None]
    segmentation_job_id: Mapped[int | None] = mapped_column(ForeignKey("jobs.id"))
    uploaded_by: Mapped[int | None] = mapped_column(ForeignKey("admins.id"), index=True)
    stored_bytes: Mapped[int] = mapped_column(default=0, server_default="0")
    downsampled_from: Mapped[int | None]


def name_key(name: str) -> str:
    """What two names that must not both exist share: uniqueness ignores case (see
    :mod:`server.services.names`)."""
    return name.lower()


def _name_key(context: Any) -> str:
    return name_key(str(context.get_current_parameters()["name"]))


class Object(Timestamped, Base):
    """An appliance (``obj001``). ``info`` keeps info.yaml's other keys verbatim. Names
    are unique regardless of case (each is a folder of the export)."""

    __tablename__ = "objects"
    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(String(100), unique=True)
    #: ``name`` in lower case, unique: no two objects' names differ only in case.
    name_key: Mapped[str] = mapped_column(String(100), unique=True, default=_name_key)
    position: Mapped[int] = mapped_column(default=0)
    fold_id: Mapped[int | None] = mapped_column(ForeignKey("folds.id"), index=True)
    #: Where the object stood in folds.json, so that an export writes it back in order.
    fold_position: Mapped[int | None]
    scene_id: Mapped[int] = mapped_column(ForeignKey("scenes.id"))
    kind: Mapped[str | None] = mapped_column(String(100))
    info: Mapped[dict[str, Any]] = mapped_column(default=dict)

    scene: Mapped[Scene] = relationship()
    parts: Mapped[list[Part]] = relationship(back_populates="object", order_by="Part.position")
    manuals: Mapped[list[Manual]] = relationship(
        back_populates="object", order_by="Manual.position"
    )


class Part(Base):
    """A part: its points in the scene (indices) and in its part frame, label, frame.

    ``frame_origin`` (3,) metres and ``frame_rotation`` (3, 3) (columns = the frame's
    axes in the world) map part-frame points to the world.
    """

    __tablename__ = "parts"
    __table_args__ = (UniqueConstraint("object_id", "name"),)
    id: Mapped[int] = mapped_column(primary_key=True)
    object_id: Mapped[int] = mapped_column(ForeignKey("objects.id", ondelete="CASCADE"))
    name: Mapped[str] = mapped_column(String(100))
    position: Mapped[int] = mapped_column(default=0)
    label: Mapped[str | None] = mapped_column(String(100))
    indices_hash: Mapped[str] = mapped_column(Hash)
    points_hash: Mapped[str] = mapped_column(Hash)
    colours_hash: Mapped[str | None] = mapped_column(Hash)
    n_points: Mapped[int]
    frame_origin: Mapped[list[Any]]
    frame_rotation: Mapped[list[Any]]
    #: Joint of the part's CAD proxy in the part frame: {type, axis, origin, range|travel}.
    joint: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    #: The scene's supervoxels the part was picked from (labelled on the platform), else None.
    supervoxels: Mapped[list[Any] | None] = mapped_column(JSON)

    object: Mapped[Object] = relationship(back_populates="parts")


class Manual(Base):
    """An object's manual. Editing one that demonstrations or assignments use makes a new
    version (a new manual, ``replaces_id`` the old one) and retires the old one: it stays,
    with its steps and their demonstrations, but is no longer served to workers."""

    __tablename__ = "manuals"
    __table_args__ = (UniqueConstraint("object_id", "name"),)
    id: Mapped[int] = mapped_column(primary_key=True)
    object_id: Mapped[int] = mapped_column(ForeignKey("objects.id", ondelete="CASCADE"))
    name: Mapped[str] = mapped_column(String(100))
    position: Mapped[int] = mapped_column(default=0)
    version: Mapped[int] = mapped_column(default=1, server_default="1")
    replaces_id: Mapped[int | None] = mapped_column(ForeignKey("manuals.id"))
    retired: Mapped[bool] = mapped_column(Boolean, default=False, server_default=sa_false())

    object: Mapped[Object] = relationship(back_populates="manuals")
    steps: Mapped[list[ManualStep]] = relationship(
        back_populates="manual", order_by="ManualStep.position"
    )


class ManualStep(Base):
    """One (part, instruction): the unit of crowd work."""

    __tablename__ = "manual_steps"
    __table_args__ = (UniqueConstraint("manual_id", "position"),)
    id: Mapped[int] = mapped_column(primary_key=True)
    manual_id: Mapped[int] = mapped_column(ForeignKey("manuals.id", ondelete="CASCADE"))
    position: Mapped[int]
    part_id: Mapped[int] = mapped_column(ForeignKey("parts.id"), index=True)
    instruction: Mapped[str] = mapped_column(Text)

    manual: Mapped[Manual] = relationship(back_populates="steps")
    part: Mapped[Part] = relationship()


class Worker(Timestamped, Base):
    """A marketplace identity as held by one browser: (``marketplace``, ``external_id``,
    ``browser``) is unique.

    ``browser`` is the SHA-256 of the random id in the browser's worker cookie: a
    marketplace id claimed from another browser is another worker, so that nobody
    borrows a worker's session, token or tasks by typing their ids into a URL. It is
    "" where what the worker holds is the code itself (a personal invite) and for
    imported workers. ``public_name`` is the pseudonym written to exports.
    """

    __tablename__ = "workers"
    __table_args__ = (UniqueConstraint("marketplace", "external_id", "browser"),)
    id: Mapped[int] = mapped_column(primary_key=True)
    marketplace: Mapped[str] = mapped_column(String(20))
    external_id: Mapped[str] = mapped_column(String(200))
    browser: Mapped[str] = mapped_column(String(64), default="", server_default="")
    public_name: Mapped[str] = mapped_column(String(100), unique=True)
    #: Marked by an owner in the quality view (e.g. for a closer look), with the reason.
    flagged: Mapped[bool] = mapped_column(Boolean, default=False, server_default=sa_false())
    flag_reason: Mapped[str | None] = mapped_column(Text)


def _lower_username(context: Any) -> str:
    return name_key(str(context.get_current_parameters()["username"]))


class Admin(Timestamped, Base):
    """An admin account. ``role``: "owner" (everything) or "labeller" (scenes, parts,
    manuals, expert demonstrations; no studies, exports, accounts or reviews)."""

    __tablename__ = "admins"
    id: Mapped[int] = mapped_column(primary_key=True)
    username: Mapped[str] = mapped_column(String(100), unique=True)
    #: The name in lower case (:func:`name_key`), unique: names are
    #: unique regardless of case, even when two requests create them at once.
    username_key: Mapped[str] = mapped_column(String(100), unique=True, default=_lower_username)
    password_hash: Mapped[str] = mapped_column(String(200))
    active: Mapped[bool] = mapped_column(Boolean, default=True)
    role: Mapped[str] = mapped_column(String(20), default="owner", server_default="owner")
    #: In every admin token; bumped by sign-out, a new password, disabling or enabling
    #: the account: every token issued before stops working (``server.security``).
    token_version: Mapped[int] = mapped_column(Integer, default=0, server_default="0")


class AuditEntry(Base):
    """One write by an admin (or by a command, ``admin_id`` None): who, what, when.

    ``action`` is a dotted verb (``admin.create``, ``model.promote``); ``target`` names
    the row (``admin:3``); ``before`` / ``after`` hold the ids or values that changed.
    """

    __tablename__ = "audit_log"
    id: Mapped[int] = mapped_column(primary_key=True)
    created_at: Mapped[dt.datetime] = mapped_column(
        DateTime(timezone=True), default=utcnow, server_default=func.now(), index=True
    )
    admin_id: Mapped[int | None] = mapped_column(ForeignKey("admins.id"), index=True)
    actor: Mapped[str] = mapped_column(String(100))
    action: Mapped[str] = mapped_column(String(100))
    target: Mapped[str] = mapped_column(String(200))
    before: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    after: Mapped[dict[str, Any] | None] = mapped_column(JSON)


class Study(Timestamped, Base):
    """A study: which (part, instruction)s it collects (its tasks, each with a target
    number of demonstrations), the tutorial task, the session size and its entry links.

    A study without tasks serves every task of the platform (the studies that sessions
    named before studies were rows). ``status``: "active" or "paused" (its links then
    open no new session; sessions already open go on). ``None`` sizes and targets
    mean the settings' defaults. ``completion_code``: the code Prolific expects back
    (None: derived from the secret key, see ``security.prolific_completion_code``).
    ``min_demonstrated_share``: the share of a session's tasks that must have a stored
    demonstration before the session completes (None: the settings' default).
    """

    __tablename__ = "studies"
    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(String(200), unique=True)
    title: Mapped[str] = mapped_column(String(200), default="", server_default="")
    status: Mapped[str] = mapped_column(String(20), default="active", server_default="active")
    session_size: Mapped[int | None]
    target_per_task: Mapped[int | None]
    tutorial_step_id: Mapped[int | None] = mapped_column(ForeignKey("manual_steps.id"))
    completion_code: Mapped[str | None] = mapped_column(String(64))
    min_demonstrated_share: Mapped[float | None] = mapped_column(Float)
    created_by: Mapped[int | None] = mapped_column(ForeignKey("admins.id"))

    tasks: Mapped[list[StudyTask]] = relationship(
        back_populates="study", order_by="StudyTask.position", cascade="all, delete-orphan"
    )
    links: Mapped[list[StudyLink]] = relationship(
        back_populates="study", order_by="StudyLink.id", cascade="all, delete-orphan"
    )
    tutorial_step: Mapped[ManualStep | None] = relationship()


class StudyTask(Base):
    """A (part, instruction) of a study and how many demonstrations it wants of it
    (``target`` None: the study's ``target_per_task``)."""

    __tablename__ = "study_tasks"
    __table_args__ = (UniqueConstraint("study_id", "step_id"),)
    id: Mapped[int] = mapped_column(primary_key=True)
    study_id: Mapped[int] = mapped_column(ForeignKey("studies.id", ondelete="CASCADE"))
    step_id: Mapped[int] = mapped_column(ForeignKey("manual_steps.id"), index=True)
    position: Mapped[int] = mapped_column(default=0)
    target: Mapped[int | None]

    study: Mapped[Study] = relationship(back_populates="tasks")
    step: Mapped[ManualStep] = relationship()


class StudyLink(Timestamped, Base):
    """An entry link of a study: ``kind`` "invite" (``?invite=CODE``, ``code`` the signed
    invite code, ``code_hash`` its SHA-256 for the look-up at entry), "mturk" (the HIT's
    ExternalQuestion URL, ``?link=TOKEN``; MTurk appends its parameters) or "prolific"
    (``?link=TOKEN`` and Prolific's parameters). A revoked link (``revoked_at``) opens no
    new session."""

    __tablename__ = "study_links"
    id: Mapped[int] = mapped_column(primary_key=True)
    study_id: Mapped[int] = mapped_column(ForeignKey("studies.id", ondelete="CASCADE"), index=True)
    kind: Mapped[str] = mapped_column(String(20))
    label: Mapped[str] = mapped_column(String(200), default="", server_default="")
    token: Mapped[str] = mapped_column(String(64), unique=True)
    code: Mapped[str | None] = mapped_column(Text)
    code_hash: Mapped[str | None] = mapped_column(Hash, unique=True)
    expires_at: Mapped[dt.datetime | None] = mapped_column(DateTime(timezone=True))
    revoked_at: Mapped[dt.datetime | None] = mapped_column(DateTime(timezone=True))
    created_by: Mapped[int | None] = mapped_column(ForeignKey("admins.id"))

    study: Mapped[Study] = relationship(back_populates="links")


class WorkSession(Timestamped, Base):
    """A worker's session: the tutorial (first session only), then N assignments.

    ``external_session`` is the marketplace's id of this visit (MTurk assignmentId,
    Prolific SESSION_ID), so that a reloaded entry link resumes the same session.
    ``study`` is the name the entry gave (an invite's study, the MTurk hitId, the
    Prolific STUDY_ID); ``study_id`` the :class:`Study` row it counts for (and
    ``link_id`` the link it came through), None for entries that name no study row.
    ``min_demonstrations``: how many of its tasks need a stored demonstration before it
    completes (the rest may be skipped).
    """

    __tablename__ = "sessions"
    __table_args__ = (UniqueConstraint("worker_id", "external_session"),)
    id: Mapped[int] = mapped_column(primary_key=True)
    worker_id: Mapped[int] = mapped_column(ForeignKey("workers.id"), index=True)
    marketplace: Mapped[str] = mapped_column(String(20))
    external_session: Mapped[str | None] = mapped_column(String(200))
    study: Mapped[str | None] = mapped_column(String(200))
    study_id: Mapped[int | None] = mapped_column(ForeignKey("studies.id"), index=True)
    link_id: Mapped[int | None] = mapped_column(ForeignKey("study_links.id"))
    #: Where MTurk wants the completion form (validated against settings), or None.
    submit_to: Mapped[str | None] = mapped_column(String(300))
    status: Mapped[str] = mapped_column(String(20), default="open")
    completion_code: Mapped[str] = mapped_column(String(64))
    completed_at: Mapped[dt.datetime | None] = mapped_column(DateTime(timezone=True))
    #: Task demonstrations the session needs to complete, fixed when it opens (its
    #: study's share of its tasks); None: a session from before the rule (none needed).
    min_demonstrations: Mapped[int | None]

    worker: Mapped[Worker] = relationship()
    study_row: Mapped[Study | None] = relationship()
    assignments: Mapped[list[Assignment]] = relationship(
        back_populates="session", order_by="Assignment.position"
    )


class Assignment(Timestamped, Base):
    """One (part, instruction) served to one worker. A worker never gets a step twice.

    ``seed_case`` says where the initial trajectory came from (see
    :func:`server.services.seeding.seed_trajectory_for`); ``seed_trajectory`` is a copy.
    """

    __tablename__ = "assignments"
    __table_args__ = (UniqueConstraint("worker_id", "step_id"),)
    id: Mapped[int] = mapped_column(primary_key=True)
    session_id: Mapped[int] = mapped_column(ForeignKey("sessions.id", ondelete="CASCADE"))
    worker_id: Mapped[int] = mapped_column(ForeignKey("workers.id"), index=True)
    step_id: Mapped[int] = mapped_column(ForeignKey("manual_steps.id"), index=True)
    position: Mapped[int]
    kind: Mapped[str] = mapped_column(String(20))  # "tutorial" | "task"
    #: open | submitted | skipped (the worker moved on without a demonstration)
    status: Mapped[str] = mapped_column(String(20), default="open")
    #: An open assignment reserves its task until then (a lease renewed by the
    #: editor's activity); a lapsed one no longer holds a place, but may be submitted.
    reserved_until: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True))
    seed_case: Mapped[str] = mapped_column(String(40))
    seed_source: Mapped[str | None] = mapped_column(String(20))
    seed_demonstration_id: Mapped[int | None]
    seed_trajectory: Mapped[list[Any]]

    session: Mapped[WorkSession] = relationship(back_populates="assignments")
    step: Mapped[ManualStep] = relationship()


class CrowdDemonstration(Timestamped, Base):
    """A crowd trajectory in the part frame, imported or submitted.

    ``names_step``: the dataset entry named its manual and step (else it pairs with
    the part's first instruction). ``step_id`` is None only for a part that no manual
    step uses. Submissions carry an ``idempotency_key`` (unique) and statistics.
    """

    __tablename__ = "crowd_demonstrations"
    __table_args__ = (
        UniqueConstraint("object_id", "uuid"),
        Index("ix_crowd_demonstrations_step_id", "step_id"),
    )
    id: Mapped[int] = mapped_column(primary_key=True)
    uuid: Mapped[str] = mapped_column(String(100))
    object_id: Mapped[int] = mapped_column(ForeignKey("objects.id", ondelete="CASCADE"))
    part_id: Mapped[int] = mapped_column(ForeignKey("parts.id"))
    step_id: Mapped[int | None] = mapped_column(ForeignKey("manual_steps.id"))
    names_step: Mapped[bool] = mapped_column(Boolean, default=True)
    position: Mapped[int] = mapped_column(default=0)
    worker_id: Mapped[int | None] = mapped_column(ForeignKey("workers.id"), index=True)
    assignment_id: Mapped[int | None] = mapped_column(ForeignKey("assignments.id"), unique=True)
    idempotency_key: Mapped[str | None] = mapped_column(String(100), unique=True)
    #: SHA-256 of the submitted body (waypoints and stats): a retry with the same key
    #: must carry the same body.
    request_hash: Mapped[str | None] = mapped_column(Hash)
    waypoints: Mapped[list[Any]]
    duration_s: Mapped[float | None] = mapped_column(Float)
    edit_count: Mapped[int | None]
    stats: Mapped[dict[str, Any]] = mapped_column(default=dict)
    extra: Mapped[dict[str, Any]] = mapped_column(default=dict)
    #: The checks made on submission, for reviewers: ``warnings`` (the server's own:
    #: "unchanged_seed", "far_from_part"), ``overridden`` (the warnings the editor showed
    #: and the worker submitted anyway), ``min_distance_to_part_m``. None for imports.
    checks: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    #: "accepted" (the default: used for training, consensus and export) or "rejected"
    #: (kept, but left out unless asked for), with the reviewer's reason.
    review: Mapped[str] = mapped_column(String(20), default="accepted", server_default="accepted")
    review_reason: Mapped[str | None] = mapped_column(Text)
    reviewed_by: Mapped[int | None] = mapped_column(ForeignKey("admins.id"))
    reviewed_at: Mapped[dt.datetime | None] = mapped_column(DateTime(timezone=True))

    object: Mapped[Object] = relationship()
    part: Mapped[Part] = relationship()
    step: Mapped[ManualStep | None] = relationship()
    worker: Mapped[Worker | None] = relationship()
    assignment: Mapped[Assignment | None] = relationship()


class TaskReport(Timestamped, Base):
    """A worker's word on an assignment: ``kind`` "skip" (the worker moved on; the
    assignment is then "skipped") or "problem" (a report; the work goes on), with a
    ``reason`` (``schemas.ReportReason``) and an optional comment. Admins read them."""

    __tablename__ = "task_reports"
    id: Mapped[int] = mapped_column(primary_key=True)
    assignment_id: Mapped[int] = mapped_column(
        ForeignKey("assignments.id", ondelete="CASCADE"), index=True
    )
    worker_id: Mapped[int] = mapped_column(ForeignKey("workers.id"), index=True)
    step_id: Mapped[int] = mapped_column(ForeignKey("manual_steps.id"), index=True)
    kind: Mapped[str] = mapped_column(String(20))
    reason: Mapped[str] = mapped_column(String(40))
    comment: Mapped[str | None] = mapped_column(Text)

    assignment: Mapped[Assignment] = relationship()
    worker: Mapped[Worker] = relationship()
    step: Mapped[ManualStep] = relationship()


class ExpertDemonstration(Timestamped, Base):
    __tablename__ = "expert_demonstrations"
    __table_args__ = (UniqueConstraint("object_id", "uuid"),)
    id: Mapped[int] = mapped_column(primary_key=True)
    uuid: Mapped[str] = mapped_column(String(100))
    object_id: Mapped[int] = mapped_column(ForeignKey("objects.id", ondelete="CASCADE"))
    part_id: Mapped[int] = mapped_column(ForeignKey("parts.id"))
    step_id: Mapped[int | None] = mapped_column(ForeignKey("manual_steps.id"), index=True)
    names_step: Mapped[bool] = mapped_column(Boolean, default=True)
    position: Mapped[int] = mapped_column(default=0)
    expert_name: Mapped[str | None] = mapped_column(String(100))
    waypoints: Mapped[list[Any]]
    extra: Mapped[dict[str, Any]] = mapped_column(default=dict)

    object: Mapped[Object] = relationship()
    part: Mapped[Part] = relationship()
    step: Mapped[ManualStep | None] = relationship()


class ModelVersion(Timestamped, Base):
    """A trained transfer model in the registry: ``status`` candidate → serving → retired.

    ``artifact_hash``: the core's saved model folder as a zip in the blob store.
    ``training`` records exactly what it was trained on (demonstration ids and their
    hash, model name and configuration, library version, feature and DTW configs,
    training time); ``metrics`` its own figures on the promotion guard's folds;
    ``evaluation`` the guard's comparison with the serving model (both models' figures),
    ``decision`` ("pending", "promoted", "refused") and ``decision_reason`` why;
    ``report`` the evaluation table (Markdown) and its plots (PNG blob hashes).
    ``parent_id``: the version that served when this one was trained (the one it was
    compared with); ``previous_id``: the version that served before this one was
    promoted (where a rollback goes). At most one version is serving (a partial unique
    index).
    """

    __tablename__ = "model_versions"
    __table_args__ = (
        Index(
            "uq_model_versions_one_serving",
            "status",
            unique=True,
            sqlite_where=text("status = 'serving'"),
            postgresql_where=text("status = 'serving'"),
        ),
    )
    id: Mapped[int] = mapped_column(primary_key=True)
    model_name: Mapped[str] = mapped_column(String(100))
    status: Mapped[str] = mapped_column(String(20), default="candidate", index=True)
    artifact_hash: Mapped[str | None] = mapped_column(Hash)
    metrics: Mapped[dict[str, Any]] = mapped_column(default=dict)
    config: Mapped[dict[str, Any]] = mapped_column(default=dict)
    job_id: Mapped[int | None] = mapped_column(ForeignKey("jobs.id"), index=True)
    parent_id: Mapped[int | None] = mapped_column(ForeignKey("model_versions.id"))
    previous_id: Mapped[int | None] = mapped_column(ForeignKey("model_versions.id"))
    training: Mapped[dict[str, Any]] = mapped_column(default=dict, server_default="{}")
    evaluation: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    decision: Mapped[str] = mapped_column(String(20), default="pending", server_default="pending")
    decision_reason: Mapped[str | None] = mapped_column(Text)
    report: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    promoted_at: Mapped[dt.datetime | None] = mapped_column(DateTime(timezone=True))
    retired_at: Mapped[dt.datetime | None] = mapped_column(DateTime(timezone=True))


#: The jobs of which one of a kind may be queued and one running (the index's condition).
ONE_AT_A_TIME = "one_at_a_time AND status IN ('queued', 'running')"


class Job(Timestamped, Base):
    """A background job: queued → running → succeeded | failed | cancelled.

    A worker claims a job with a lease (``lease_until``), renewed by its heartbeat;
    each claim gets a fresh ``claim_token`` and counts in ``attempts``. A job whose
    lease has expired (its worker was killed) is claimed again, up to ``max_attempts``,
    then fails with the reason. ``progress``: phase, fold, epoch, percent, message.
    ``dedupe_key`` (unique) keeps automatic jobs from being enqueued twice.
    ``priority``: the claim order (lower first, ``services.jobs.JobPriority``).
    ``one_at_a_time`` jobs (retraining) run one of their kind at a time and at most one
    of them waits (a partial unique index): a new request joins the queued one.
    """

    __tablename__ = "jobs"
    __table_args__ = (
        Index(
            "uq_jobs_one_at_a_time",
            "kind",
            "status",
            unique=True,
            sqlite_where=text(ONE_AT_A_TIME),
            postgresql_where=text(ONE_AT_A_TIME),
        ),
    )
    id: Mapped[int] = mapped_column(primary_key=True)
    kind: Mapped[str] = mapped_column(String(40))
    status: Mapped[str] = mapped_column(String(20), default="queued", index=True)
    payload: Mapped[dict[str, Any]] = mapped_column(default=dict)
    result: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    error: Mapped[str | None] = mapped_column(Text)
    claimed_by: Mapped[str | None] = mapped_column(String(200))
    claimed_at: Mapped[dt.datetime | None] = mapped_column(DateTime(timezone=True))
    finished_at: Mapped[dt.datetime | None] = mapped_column(DateTime(timezone=True))
    lease_until: Mapped[dt.datetime | None] = mapped_column(DateTime(timezone=True))
    heartbeat_at: Mapped[dt.datetime | None] = mapped_column(DateTime(timezone=True))
    claim_token: Mapped[str | None] = mapped_column(String(32))
    attempts: Mapped[int] = mapped_column(default=0, server_default="0")
    max_attempts: Mapped[int] = mapped_column(default=3, server_default="3")
    cancel_requested: Mapped[bool] = mapped_column(
        Boolean, default=False, server_default=sa_false()
    )
    progress: Mapped[dict[str, Any]] = mapped_column(default=dict, server_default="{}")
    dedupe_key: Mapped[str | None] = mapped_column(String(100), unique=True)
    priority: Mapped[int] = mapped_column(default=1, server_default="1")
    one_at_a_time: Mapped[bool] = mapped_column(Boolean, default=False, server_default=sa_false())


class ApiKey(Base):
    """A robot's API key: only the SHA-256 of the key is stored (``key_hash``), with its
    first characters (``prefix``) so that owners can tell keys apart."""

    __tablename__ = "api_keys"
    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(String(100))
    prefix: Mapped[str] = mapped_column(String(16))
    key_hash: Mapped[str] = mapped_column(Hash, unique=True)
    created_at: Mapped[dt.datetime] = mapped_column(
        DateTime(timezone=True), default=utcnow, server_default=func.now()
    )
    created_by: Mapped[int | None] = mapped_column(ForeignKey("admins.id"))
    revoked_at: Mapped[dt.datetime | None] = mapped_column(DateTime(timezone=True))
    #: When a robot last authenticated with the key (to the minute: written at most once
    #: a minute, so that predictions do not all write).
    last_used_at: Mapped[dt.datetime | None] = mapped_column(DateTime(timezone=True))


class RateLimitCounter(Base):
    """A rate limit's counter in its fixed window (``server.ratelimit.DatabaseStorage``):
    shared by every process of a deployment. ``expires_at`` in seconds since the epoch."""

    __tablename__ = "rate_limits"
    key: Mapped[str] = mapped_column(String(255), primary_key=True)
    count: Mapped[int]
    expires_at: Mapped[float] = mapped_column(Float, index=True)
