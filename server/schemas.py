"""Request and response bodies (pydantic), kept apart from the tables.

Families per resource: ``XCreate`` (request), ``XPublic`` (response). Geometry is
in the part frame unless a name says world: metres, unit quaternions (x, y, z, w).
"""

from __future__ import annotations

import datetime as dt
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

#: A marketplace id: letters, digits, '_', '-', '.', ':' (no slashes, no spaces).
ExternalId = Annotated[str, Field(min_length=1, max_length=100, pattern=r"^[A-Za-z0-9_.:\-]+$")]
Finite = Annotated[float, Field(allow_inf_nan=False)]
GripperName = Literal["open", "closed", "holding"]
#: "owner": everything; "labeller": scenes, parts, manuals, expert demonstrations.
AdminRole = Literal["owner", "labeller"]
SeedCase = Literal["other_object_same_fold", "expert_same_object", "crowd_same_object", "default"]
#: "skipped": the worker moved on without a demonstration (``POST .../skip``).
AssignmentStatus = Literal["open", "submitted", "skipped"]
#: What the checks before submitting warn about (the worker may submit anyway):
#: the seeded trajectory unchanged; the gripper never near the target part.
SubmitWarning = Literal["unchanged_seed", "far_from_part"]
#: Why a worker skips a task or reports a problem with it.
ReportReason = Literal[
    "part_mismatch", "instruction_unclear", "scene_problem", "editor_problem", "cannot_do", "other"
]
TaskReportKind = Literal["skip", "problem"]


class Strict(BaseModel):
    """A request body: unknown fields refused, no NUL characters (PostgreSQL refuses them),
    strict types (no string or boolean where a number is due: ``"0.01"``, ``true``)."""

    model_config = ConfigDict(extra="forbid", populate_by_name=True, strict=True)

    @field_validator("*", mode="after")
    @classmethod
    def _no_nul(cls, value: Any) -> Any:
        if isinstance(value, str) and "\x00" in value:
            raise ValueError("must not contain NUL characters")
        return value


# -- entry -------------------------------------------------------------------------------
class InviteEntryCreate(Strict):
    """An invite link ``?invite=CODE`` (plain, or personal: the code names the
    participant); ends with a completion code."""

    marketplace: Literal["invite"]
    invite: str = Field(min_length=1, max_length=500)

    @model_validator(mode="before")
    @classmethod
    def _no_participant(cls, data: Any) -> Any:
        if isinstance(data, dict) and "participant" in data:
            raise ValueError(
                "participant is not accepted: a personal invite link's code names its "
                "participant (ask the study's owner for one)"
            )
        return data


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
    status: AssignmentStatus


class SessionPublic(BaseModel):
    id: int
    marketplace: str
    status: Literal["open", "completed"]
    assignments: list[AssignmentSummary]
    remaining: int = Field(description="assignments still open")


class EntryPublic(BaseModel):
    """``mode`` "preview": MTurk preview, nothing stored; else the session, whose
    credential is in the session cookie set by this answer."""

    mode: Literal["preview", "session"]
    token: str | None = Field(
        default=None,
        description="a bearer token, only when asked for (?bearer=true): for clients "
        "without cookies; browsers use the cookie",
    )
    csrf_token: str | None = Field(
        default=None, description="send it as X-CSRF-Token with requests that change state"
    )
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


class ObjectRef(BaseModel):
    """The appliance of an assignment: ``display_name`` is what the editor shows
    (its kind, e.g. "Espresso machine"; "Appliance" when the dataset names none)."""

    name: str
    kind: str | None
    display_name: str


class ChecksPublic(BaseModel):
    """What the checks before submitting use (one source of truth: the settings)."""

    near_part_m: float = Field(
        description="the gripper should come this close (metres) to the target part's points"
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
    status: AssignmentStatus
    instruction: str
    object: ObjectRef
    scene: SceneRef
    part: PartPayload
    manual: ManualPublic
    seed: SeedPublic
    limits: LimitsPublic
    checks: ChecksPublic
    lease_s: int = Field(
        description="the task stays reserved this long after the editor's last activity; "
        "the editor renews it (POST .../heartbeat) while the worker edits"
    )


class LeasePublic(BaseModel):
    assignment_id: int
    status: AssignmentStatus
    reserved_until: dt.datetime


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
    waypoints: list[WaypointIn] = Field(min_length=2, description="at least two distinct")
    stats: DemonstrationStats
    overridden_warnings: list[SubmitWarning] = Field(
        default_factory=list,
        max_length=2,
        description="the warnings the editor showed before submitting, which the worker "
        "chose to override (recorded for reviewers; the server makes its own checks too)",
    )

    @field_validator("overridden_warnings")
    @classmethod
    def _distinct(cls, value: list[str]) -> list[str]:
        if len(set(value)) != len(value):
            raise ValueError("each warning at most once")
        return value


class DemonstrationPublic(BaseModel):
    id: int
    uuid: str
    assignment_id: int
    waypoints: list[WaypointPublic]
    warnings: list[SubmitWarning] = Field(
        default_factory=list, description="what the server's checks found (stored for review)"
    )


class TaskReportCreate(Strict):
    """Why the worker skips the task or reports a problem with it."""

    reason: ReportReason
    comment: str | None = Field(default=None, max_length=500)


class TaskReportPublic(BaseModel):
    id: int
    assignment_id: int
    kind: TaskReportKind
    reason: ReportReason
    comment: str | None
    created_at: dt.datetime
    assignment_status: AssignmentStatus


# -- admin ------------------------------------------------------------------------------------
class AdminLogin(Strict):
    username: str = Field(min_length=1, max_length=100)
    password: str = Field(min_length=1, max_length=200)


class InviteCreate(Strict):
    """A plain invite (anyone with the link) or, with ``participant``, a personal one."""

    study: ExternalId
    participant: ExternalId | None = None
    expires_in_days: int | None = Field(
        default=None, ge=1, le=3650, description="default: the settings' invite_expiry_days"
    )


class InvitePublic(BaseModel):
    code: str
    link: str = Field(description="the entry link's path and query")
    study: str
    participant: str | None
    expires_at: dt.datetime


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


class TaskReportRecord(BaseModel):
    """A skip or problem report, for admins: which worker, task and why."""

    id: int
    created_at: dt.datetime
    kind: TaskReportKind
    reason: ReportReason
    comment: str | None
    assignment_id: int
    worker: str = Field(description="the worker's pseudonym (as in exports)")
    object: str
    manual: str
    step: int
    part: str
    instruction: str


class TaskReportsPublic(BaseModel):
    data: list[TaskReportRecord]
    count: int = Field(description="matching reports in all (not only this page)")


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
