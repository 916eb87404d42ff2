"""Request and response bodies (pydantic), kept apart from the tables.

Families per resource: ``XCreate`` (request), ``XPublic`` (response). Geometry is
in the part frame unless a name says world: metres, unit quaternions (x, y, z, w).
"""

from __future__ import annotations

import datetime as dt
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, WithJsonSchema, field_validator

#: A marketplace id: letters, digits, '_', '-', '.', ':' (no slashes, no spaces).
ExternalId = Annotated[str, Field(min_length=1, max_length=100, pattern=r"^[A-Za-z0-9_.:\-]+$")]
Finite = Annotated[float, Field(allow_inf_nan=False)]
GripperName = Literal["open", "closed", "holding"]
#: "owner": everything; "labeller": scenes, parts, manuals, expert demonstrations.
AdminRole = Literal["owner", "labeller"]
SeedCase = Literal["other_object_same_fold", "expert_same_object", "crowd_same_object", "default"]


class Strict(BaseModel):
    """A request body: unknown fields refused, no NUL characters (PostgreSQL refuses them)."""

    model_config = ConfigDict(extra="forbid", populate_by_name=True)

    @field_validator("*", mode="after")
    @classmethod
    def _no_nul(cls, value: Any) -> Any:
        if isinstance(value, str) and "\x00" in value:
            raise ValueError("must not contain NUL characters")
        return value


# -- entry -------------------------------------------------------------------------------
class InviteEntryCreate(Strict):
    """A plain invite link ``?invite=CODE[&participant=ID]``; ends with a completion code."""

    marketplace: Literal["invite"]
    invite: str = Field(min_length=1, max_length=500)
    participant: ExternalId | None = None


class MTurkEntryCreate(Strict):
    """MTurk ExternalQuestion parameters; ``ASSIGNMENT_ID_NOT_AVAILABLE`` is preview."""

    marketplace: Literal["mturk"]
    assignment_id: ExternalId = Field(alias="assignmentId")
    hit_id: ExternalId = Field(alias="hitId")
    worker_id: ExternalId | None = Field(default=None, alias="workerId")
    turk_submit_to: str | None = Field(default=None, alias="turkSubmitTo", max_length=300)


class ProlificEntryCreate(Strict):
    """Prolific URL parameters; the session ends with the completion-code redirect."""

    marketplace: Literal["prolific"]
    prolific_pid: ExternalId = Field(alias="PROLIFIC_PID")
    study_id: ExternalId = Field(alias="STUDY_ID")
    session_id: ExternalId = Field(alias="SESSION_ID")


EntryCreate = Annotated[
    InviteEntryCreate | MTurkEntryCreate | ProlificEntryCreate, Field(discriminator="marketplace")
]


class AssignmentSummary(BaseModel):
    id: int
    kind: Literal["tutorial", "task"]
    position: int
    status: Literal["open", "submitted"]


class SessionPublic(BaseModel):
    id: int
    marketplace: str
    status: Literal["open", "completed"]
    assignments: list[AssignmentSummary]
    remaining: int


class EntryPublic(BaseModel):
    """``mode`` "preview": MTurk preview, nothing stored; else a worker token and session."""

    mode: Literal["preview", "session"]
    token: str | None = None
    session: SessionPublic | None = None
    message: str


class SubmitForm(BaseModel):
    """An HTML form the browser posts to finish (MTurk ``externalSubmit``)."""

    action: str
    method: Literal["POST"] = "POST"
    fields: dict[str, str]


class CompletionPublic(BaseModel):
    completion_code: str
    redirect_url: str | None = None
    submit_form: SubmitForm | None = None


# -- assignments ----------------------------------------------------------------------------
class WaypointIn(Strict):
    gripper: GripperName
    translation: Annotated[list[Finite], Field(min_length=3, max_length=3)]
    rotation: Annotated[list[Finite], Field(min_length=4, max_length=4)]


class WaypointPublic(BaseModel):
    gripper: GripperName
    translation: list[float]
    rotation: list[float]


class PartFramePublic(BaseModel):
    """``origin`` (3,) metres; ``rotation`` (3, 3), columns = the frame's axes in the world."""

    origin: list[float]
    rotation: list[list[float]]


class PartPayload(BaseModel):
    name: str
    label: str | None
    frame: PartFramePublic
    points: list[list[float]] = Field(
        description="(K, 3) part-frame points in metres, downsampled, rounded to 0.1 mm"
    )
    joint: dict[str, Any] | None = Field(
        description="CAD-proxy joint in the part frame: type, axis, origin, range or travel"
    )


class ManualStepPublic(BaseModel):
    part: str
    instruction: str


class ManualPublic(BaseModel):
    name: str
    steps: list[ManualStepPublic]
    step: int = Field(description="index of this assignment's step")


class SceneRef(BaseModel):
    url: str = Field(description="gzip-compressed binary little-endian PLY, world frame")
    levels_of_detail: list[int]
    lod_points: list[int] = Field(description="points in the PLY at each level of detail")
    n_points: int


class SeedPublic(BaseModel):
    case: SeedCase
    source: Literal["crowd", "expert"] | None
    waypoints: list[WaypointPublic]


class LimitsPublic(BaseModel):
    max_waypoints: int
    workspace_half_extent_m: float


class AssignmentPayload(BaseModel):
    id: int
    session_id: int
    kind: Literal["tutorial", "task"]
    position: int
    status: Literal["open", "submitted"]
    instruction: str
    scene: SceneRef
    part: PartPayload
    manual: ManualPublic
    seed: SeedPublic
    limits: LimitsPublic


class DemonstrationStats(Strict):
    duration_s: Finite = Field(ge=0, description="time from opening to submitting, seconds")
    edit_count: int = Field(ge=0, le=1_000_000, description="number of edits made")
    waypoints_added: int = Field(default=0, ge=0, le=1_000_000)
    waypoints_removed: int = Field(default=0, ge=0, le=1_000_000)


class DemonstrationCreate(Strict):
    idempotency_key: str = Field(
        min_length=8,
        max_length=100,
        pattern=r"^[A-Za-z0-9_\-]+$",
        description="the same key on a retry returns the stored demonstration",
    )
    waypoints: list[WaypointIn] = Field(min_length=1)
    stats: DemonstrationStats


class DemonstrationPublic(BaseModel):
    id: int
    uuid: str
    assignment_id: int
    waypoints: list[WaypointPublic]


# -- admin ------------------------------------------------------------------------------------
class AdminLogin(Strict):
    username: str = Field(min_length=1, max_length=100)
    password: str = Field(min_length=1, max_length=200)


class Token(BaseModel):
    access_token: str
    token_type: Literal["bearer"] = "bearer"


class AdminPublic(BaseModel):
    id: int
    username: str
    role: AdminRole
    active: bool
    created_at: dt.datetime


class AdminsPublic(BaseModel):
    data: list[AdminPublic]
    count: int


class AuditEntryPublic(BaseModel):
    """One write: who (``actor``; ``admin_id`` None for the command line), what, when."""

    id: int
    created_at: dt.datetime
    admin_id: int | None
    actor: str
    action: str
    target: str
    before: dict[str, Any] | None
    after: dict[str, Any] | None


class AuditPublic(BaseModel):
    data: list[AuditEntryPublic]
    count: int = Field(description="matching entries in all (not only this page)")


class TaskProgress(BaseModel):
    object: str
    manual: str
    step: int
    part: str
    fold: int | None
    crowd_demonstrations: int
    open_assignments: int


class ProgressPublic(BaseModel):
    data: list[TaskProgress]
    count: int


class Message(BaseModel):
    message: str


# -- admin dashboard and export -------------------------------------------------------------
class FoldPublic(BaseModel):
    id: int
    objects: int


class FoldsPublic(BaseModel):
    data: list[FoldPublic]
    count: int


class ObjectPublic(BaseModel):
    id: int
    name: str
    fold: int | None
    kind: str | None
    scene_id: int
    parts: int
    manuals: int


class ObjectsPublic(BaseModel):
    data: list[ObjectPublic]
    count: int


class PartPublic(BaseModel):
    id: int
    name: str
    label: str | None
    n_points: int
    frame: PartFramePublic
    joint: dict[str, Any] | None


class ManualDetail(BaseModel):
    id: int
    name: str
    steps: list[ManualStepPublic]


class SceneDetail(BaseModel):
    """A world-frame point cloud; ``bounds`` (2, 3) metres: minimum and maximum corner."""

    id: int
    n_points: int
    has_colours: bool
    bounds: list[list[float]]
    levels_of_detail: list[int] = Field(description="point budget of each level, coarse first")
    objects: list[str]


class ObjectDetail(ObjectPublic):
    part_list: list[PartPublic]
    manual_list: list[ManualDetail]


class DemonstrationRecord(BaseModel):
    """One demonstration as the JSON export gives it (part frame)."""

    id: int
    source: Literal["crowd", "expert"]
    uuid: str
    object: str
    fold: int | None
    part: str
    manual: str | None
    step: int | None
    worker: str | None
    created_at: dt.datetime
    waypoints: list[WaypointPublic]
    duration_s: float | None = None
    edit_count: int | None = None


class DemonstrationsPublic(BaseModel):
    data: list[DemonstrationRecord]
    count: int = Field(description="matching demonstrations in all (not only this page)")


# -- the learning loop: predictions for robots ---------------------------------------------
#: "part": points and trajectories in the part frame; "world": points in the world frame
#: (z up), the part frame computed from them as the core does, trajectories returned in
#: the world frame.
Frame = Literal["part", "world"]


#: A point cloud as JSON rows. Checked by numpy, not row by row here (thousands of
#: numbers a request: pydantic's per-number validation cost more than the prediction);
#: the schema is what the rows must be.
PointRows = Annotated[
    list[Any],
    WithJsonSchema(
        {
            "type": "array",
            "items": {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 6},
        }
    ),
]


class PredictCreate(Strict):
    """One (part, instruction): the part's points and what to do with it."""

    points: PointRows = Field(
        description="(N, 3) x, y, z metres, or (N, 6) with r, g, b 0..255, one row a point"
    )
    instruction: str = Field(description='e.g. "Pull the lever down"')
    frame: Frame = "part"
    k: int = Field(default=1, description="how many trajectories, best first")
    viewpoint: Annotated[list[Finite], Field(min_length=3, max_length=3)] | None = Field(
        default=None,
        description="world frame only: the sensor's position (default: the origin); the "
        "part frame's x axis points towards it",
    )


class PredictBatchCreate(Strict):
    queries: list[PredictCreate] = Field(min_length=1)


class TrajectorySource(BaseModel):
    """The training demonstration a trajectory is (None where it is unknown)."""

    uuid: str
    demonstration_id: int | None
    source: Literal["crowd", "expert"] | None
    object: str | None


class RankedTrajectory(BaseModel):
    rank: int
    score: float = Field(description="the model's score; higher is better")
    source: TrajectorySource
    waypoints: list[WaypointPublic]


class PredictionPublic(BaseModel):
    model_version: int
    model: str
    frame: Frame
    part_frame: PartFramePublic | None = Field(
        description="world frame: the part frame computed from the points"
    )
    trajectories: list[RankedTrajectory]


class PredictionsPublic(BaseModel):
    """A batch's answers, in the order of its queries, all from one model version."""

    model_version: int
    model: str
    data: list[PredictionPublic]
    count: int


class RetrainStatus(BaseModel):
    job_id: int
    status: str
    phase: str | None
    percent: float | None


class ServingStatus(BaseModel):
    """Whether this server process can predict, and the newest retraining."""

    status: Literal["serving", "loading", "no_model"]
    version: int | None
    model: str | None
    message: str
    retrain: RetrainStatus | None


# -- the learning loop: the admin's side (model registry, jobs, API keys) ----------------
ModelStatus = Literal["candidate", "serving", "retired"]
ModelDecision = Literal["pending", "promoted", "refused"]
JobStatus = Literal["queued", "running", "succeeded", "failed", "cancelled"]


class ModelVersionPublic(BaseModel):
    """A model version; ``training`` says what it was trained on (counts, the SHA-256 of
    the demonstration ids, model, configs, library version, time), ``metrics`` its own
    figures on the promotion guard's folds, ``decision`` the guard's."""

    id: int
    model_name: str
    status: ModelStatus
    decision: ModelDecision
    decision_reason: str | None
    created_at: dt.datetime
    promoted_at: dt.datetime | None
    retired_at: dt.datetime | None
    parent_id: int | None = Field(description="the version serving when this one was trained")
    previous_id: int | None = Field(description="the version that served before this one")
    job_id: int | None
    metrics: dict[str, Any]
    training: dict[str, Any]


class ModelVersionsPublic(BaseModel):
    data: list[ModelVersionPublic]
    count: int = Field(description="matching versions in all (not only this page)")


class ModelVersionDetail(ModelVersionPublic):
    """With the configuration, the demonstration ids, the evaluation (both models'
    figures, fold by fold), the report table and the plots' URLs."""

    config: dict[str, Any]
    evaluation: dict[str, Any] | None
    report_markdown: str | None
    plots: dict[str, str] = Field(description="plot name → URL of the PNG")
    artifact_url: str | None = Field(description="the core's saved model folder as a zip")


class JobProgress(BaseModel):
    phase: str | None = None
    percent: float | None = None
    fold: int | None = None
    model: str | None = None
    epoch: int | None = None
    epochs: int | None = None
    step: int | None = None
    steps: int | None = None
    message: str | None = None


class JobPublic(BaseModel):
    id: int
    kind: str
    status: JobStatus
    payload: dict[str, Any]
    result: dict[str, Any] | None
    error: str | None
    progress: JobProgress
    attempts: int
    max_attempts: int
    cancel_requested: bool
    claimed_by: str | None
    claimed_at: dt.datetime | None
    lease_until: dt.datetime | None
    finished_at: dt.datetime | None
    created_at: dt.datetime


class JobsPublic(BaseModel):
    data: list[JobPublic]
    count: int = Field(description="matching jobs in all (not only this page)")


class RetrainJobCreate(Strict):
    """Retrain now: the recipe defaults to the settings' (``RETRAIN_MODEL`` ...)."""

    kind: Literal["retrain"]
    model: str | None = Field(default=None, max_length=100, description="a registry name")
    preset: Literal["default", "quick"] | None = None
    config: dict[str, Any] | None = Field(default=None, description="options over the preset")


class EvaluateJobCreate(Strict):
    """Evaluate a stored version against the serving one (figures stored, no promotion)."""

    kind: Literal["evaluate"]
    version: int = Field(ge=1, le=2_147_483_647)


JobCreate = Annotated[RetrainJobCreate | EvaluateJobCreate, Field(discriminator="kind")]


class ApiKeyCreate(Strict):
    name: str = Field(min_length=1, max_length=100, pattern=r"^[\w .:@\-]+$")


class ApiKeyPublic(BaseModel):
    """A robot's API key: ``prefix`` is its first characters (the rest is never shown)."""

    id: int
    name: str
    prefix: str
    created_at: dt.datetime
    revoked_at: dt.datetime | None


class ApiKeyCreated(ApiKeyPublic):
    key: str = Field(description="the key itself: shown this once, stored hashed")


class ApiKeysPublic(BaseModel):
    data: list[ApiKeyPublic]
    count: int
