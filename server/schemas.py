"""Request and response bodies (pydantic), kept apart from the tables.

Families per resource: ``XCreate`` (request), ``XPublic`` (response). Geometry is
in the part frame unless a name says world: metres, unit quaternions (x, y, z, w).
"""

from __future__ import annotations

import datetime as dt
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, WithJsonSchema, field_validator, model_validator

#: A marketplace id: letters, digits, '_', '-', '.', ':' (no slashes, no spaces).
ExternalId = Annotated[str, Field(min_length=1, max_length=100, pattern=r"^[A-Za-z0-9_.:\-]+$")]
Finite = Annotated[float, Field(allow_inf_nan=False)]
GripperName = Literal["open", "closed", "holding"]
#: "owner": everything; "labeller": scenes, parts, manuals, expert demonstrations.
AdminRole = Literal["owner", "labeller"]
#: The ``link=`` of a study's MTurk or Prolific entry link (``StudyLink.token``).
LinkToken = Annotated[str, Field(min_length=8, max_length=64, pattern=r"^[A-Za-z0-9_\-]+$")]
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
    link: LinkToken | None = Field(default=None, description="the study link's ``link=``")


class ProlificEntryCreate(Strict):
    """Prolific URL parameters; the session ends with the completion-code redirect."""

    marketplace: Literal["prolific"]
    prolific_pid: ExternalId = Field(alias="PROLIFIC_PID")
    study_id: ExternalId = Field(alias="STUDY_ID")
    session_id: ExternalId = Field(alias="SESSION_ID")
    link: LinkToken | None = Field(default=None, description="the study link's ``link=``")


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
    demonstrations_needed: int = Field(
        description="task demonstrations this session needs before it completes"
    )
    skips_left: int = Field(description="tasks the worker may still skip in this session")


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
    unchanged_seed_m: float = Field(
        description="a waypoint moved less than this (metres) from the seed's is not moved"
    )
    unchanged_seed_deg: float = Field(
        description="a waypoint turned less than this (degrees) from the seed's is not turned"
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


#: A submission's key: the same key on a retry gives back the stored demonstration.
IdempotencyKey = Annotated[
    str,
    Field(
        min_length=8,
        max_length=100,
        pattern=r"^[A-Za-z0-9_\-]+$",
        description="the same key on a retry returns the stored demonstration",
    ),
]
SubmittedWaypoints = Annotated[
    list[WaypointIn], Field(min_length=2, description="at least two distinct")
]


class DemonstrationCreate(Strict):
    idempotency_key: IdempotencyKey
    waypoints: SubmittedWaypoints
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
    expires_in: int = Field(description="seconds until the token expires (refresh before)")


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
    demonstrations: int = Field(description="accepted crowd demonstrations of its objects")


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
    demonstrations: int = Field(description="accepted crowd demonstrations")
    fold_locked: bool = Field(
        description="seeds crossed between this object and another: its fold cannot change"
    )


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
    supervoxels: list[int] | None = Field(description="picked supervoxels (None: imported)")
    demonstrations: int = Field(description="crowd and expert demonstrations of the part")


class ManualStepDetail(BaseModel):
    id: int
    position: int
    part_id: int
    part: str
    instruction: str
    demonstrations: int


class ManualDetail(BaseModel):
    """``retired``: replaced by a newer version (kept for its demonstrations, not served)."""

    id: int
    name: str
    version: int
    retired: bool
    replaces: str | None
    steps: list[ManualStepDetail]


class PlanePublic(BaseModel):
    """The support plane of an uploaded scan: in the world frame it is z = 0, normal up."""

    coefficients: list[float] = Field(
        description="(a, b, c, d) in the file's (sensor) frame, (a, b, c) the unit normal, up"
    )
    inliers: int = Field(description="points within the fit's distance of the plane")
    inlier_share: float
    orientation: str = Field(
        description="what decided which side is up: points, sensor, hint, given, flipped"
    )
    world_from_sensor: list[list[float]] = Field(description="(4, 4) rigid transform")
    sensor_position: list[float] = Field(description="(3,) the file's origin in the world, m")


#: A background job's status (``jobs.status``).
JobStatus = Literal["queued", "running", "succeeded", "failed", "cancelled"]


class SegmentationPublic(BaseModel):
    """The scene's supervoxels: ``status`` "none" until a segmentation job is queued."""

    status: Literal["none", JobStatus]
    job_id: int | None
    supervoxels: int | None
    error: str | None = None
    percent: float | None = Field(
        default=None, description="the job's progress (0..100) as its worker last wrote it"
    )


class SceneDetail(BaseModel):
    """A world-frame point cloud; ``bounds`` (2, 3) metres: minimum and maximum corner."""

    id: int
    n_points: int
    has_colours: bool
    bounds: list[list[float]]
    levels_of_detail: list[int] = Field(description="point budget of each level, coarse first")
    objects: list[str]
    object_ids: list[int]
    source_name: str | None = Field(description="the uploaded file's name (None: imported)")
    source_format: str | None
    dropped_points: int = Field(description="invalid points (NaN, infinite) the file held")
    downsampled_from: int | None = Field(
        default=None,
        description="the valid points of a file over max_scene_points (the scene keeps a "
        "uniform subset of n_points of them); None: the scene holds every valid point",
    )
    organized_shape: list[int] | None = Field(description="(width, height) of an organized frame")
    plane: PlanePublic | None
    segmentation: SegmentationPublic


class SceneUploadPublic(BaseModel):
    scene: SceneDetail
    object: ObjectPublic


class PlaneChange(Strict):
    """Re-orient an uploaded scan: ``flip`` up and down; ``estimate`` the plane again whose
    normal lies near ``up_hint``; or ``set`` it to ``coefficients`` (a, b, c, d), (a, b, c)
    pointing up. Vectors are in the scene's current world frame."""

    mode: Literal["flip", "estimate", "set"]
    coefficients: Annotated[list[Finite], Field(min_length=4, max_length=4)] | None = None
    up_hint: Annotated[list[Finite], Field(min_length=3, max_length=3)] | None = None


class PartPoints(BaseModel):
    id: int
    name: str
    label: str | None
    points: list[int] = Field(description="indices into this level of detail's points")


class SceneLabels(BaseModel):
    """What the labelling view colours, for the points of the scene PLY at ``lod``."""

    scene_id: int
    lod: int
    n_points: int = Field(description="points at this level of detail, in the PLY's order")
    n_supervoxels: int | None
    supervoxels: list[int] | None = Field(description="the supervoxel of each point")
    edges: list[list[int]] | None = Field(description="(E, 2) adjacent supervoxels, i < j")
    parts: list[PartPoints]


class ObjectDetail(ObjectPublic):
    part_list: list[PartPublic]
    manual_list: list[ManualDetail]


class SeedRef(BaseModel):
    """Where a submitted demonstration started: the seed's ``case`` and, unless it was the
    neutral default, the seeding trajectory (``source``, its ``demonstration_id`` and
    ``trajectory``, the uuid it has in the export)."""

    case: SeedCase
    source: Literal["crowd", "expert"] | None
    demonstration_id: int | None
    trajectory: str | None


class DemonstrationRecord(BaseModel):
    """One demonstration as the JSON export gives it (part frame). ``object_id`` is the
    object's id in the API; ``object`` its folder name in the Robobarista zip."""

    id: int
    source: Literal["crowd", "expert"]
    uuid: str
    object_id: int
    object: str
    fold: int | None
    part: str
    manual: str | None
    step: int | None
    instruction: str | None = Field(description="the instruction of the demonstrated step")
    worker: str | None
    study: str | None = Field(description="the study of the session it was submitted in")
    study_id: int | None = Field(description="that study's id in the API (None: no study row)")
    seed: SeedRef | None = Field(description="None for imported demonstrations")
    review: Literal["accepted", "rejected"]
    review_reason: str | None = None
    created_at: dt.datetime
    waypoints: list[WaypointPublic]
    duration_s: float | None = None
    edit_count: int | None = None


class DemonstrationsPublic(BaseModel):
    data: list[DemonstrationRecord]
    count: int = Field(description="matching demonstrations in all (not only this page)")


# -- labelling: parts, manuals, folds ------------------------------------------------------------
Label = Annotated[str, Field(min_length=1, max_length=100)]
Vector3 = Annotated[list[Finite], Field(min_length=3, max_length=3)]


class JointIn(Strict):
    """The joint of a part's moving proxy, in the part frame: ``revolute`` about ``axis``
    through ``origin`` over ``range`` (radians), ``prismatic`` along ``axis`` by ``travel``
    (metres), or ``press`` (a button pushed ``travel`` along ``axis``)."""

    type: Literal["revolute", "prismatic", "press"]
    axis: Vector3
    origin: Vector3 = Field(default_factory=lambda: [0.0, 0.0, 0.0])
    range: Annotated[list[Finite], Field(min_length=2, max_length=2)] | None = None
    travel: Finite | None = None


class PartCreate(Strict):
    """A part from supervoxels of its object's scene; named ``part_N`` (the next free N)."""

    supervoxels: list[Annotated[int, Field(ge=0, le=100_000_000)]] = Field(
        min_length=1, max_length=1_000_000
    )
    label: Label | None = None
    joint: JointIn | None = None


class PartUpdate(Strict):
    """Only the fields given change (``null`` clears the label or the joint)."""

    supervoxels: list[Annotated[int, Field(ge=0, le=100_000_000)]] | None = Field(
        default=None, min_length=1, max_length=1_000_000
    )
    label: Label | None = None
    joint: JointIn | None = None


class PartClassesPublic(BaseModel):
    data: list[str]
    count: int


class ManualStepIn(Strict):
    part_id: int = Field(ge=1, le=2_147_483_647)
    instruction: str = Field(min_length=1, max_length=2000)


class ManualWrite(Strict):
    """A manual's steps, in order (the whole list: add, reorder, edit and delete at once)."""

    steps: list[ManualStepIn] = Field(min_length=1, max_length=100)


class ManualSaved(BaseModel):
    """``versioned``: the manual had demonstrations, so the edit made a new version."""

    manual: ManualDetail
    versioned: bool
    message: str


class FoldChange(Strict):
    fold: int | None = Field(ge=1, le=1000)


class FoldBalance(Strict):
    """Balance by accepted crowd demonstrations: place the objects without a fold
    (``only_unassigned``), or move every object whose seeds did not cross."""

    only_unassigned: bool = True


class FoldMove(BaseModel):
    object_id: int
    object: str
    before: int | None
    after: int


class FoldMovesPublic(BaseModel):
    data: list[FoldMove]
    count: int


# -- quality ---------------------------------------------------------------------------------------
Review = Literal["accepted", "rejected"]


class TaskQuality(BaseModel):
    """A (part, instruction): its accepted crowd demonstrations, their consensus τ*, the
    others' median DTW-MT to it; ``gold``: an expert demonstrated it."""

    step_id: int
    object_id: int
    object: str
    manual: str
    step: int
    part_id: int
    part: str
    instruction: str
    fold: int | None
    demonstrations: int
    rejected: int
    consensus_id: int | None
    median_dtw_mt: float | None
    gold: bool
    median_dtw_mt_to_expert: float | None


class TasksQualityPublic(BaseModel):
    data: list[TaskQuality]
    count: int


class DemonstrationQuality(BaseModel):
    """A crowd demonstration of a task: DTW-MT to the consensus (and to the expert)."""

    id: int
    uuid: str
    worker_id: int | None
    worker: str | None
    review: Review
    review_reason: str | None
    consensus: bool
    dtw_mt_to_consensus: float | None
    dtw_mt_to_expert: float | None
    unchanged_seed: bool | None = Field(description="submitted as seeded (None: imported)")
    duration_s: float | None
    waypoints: list[WaypointPublic]
    training_problem: str | None = Field(
        default=None,
        description="why retraining leaves this demonstration out (None: it is learnt from)",
    )


class ExpertPublic(BaseModel):
    id: int
    uuid: str
    expert: str | None
    waypoints: list[WaypointPublic]


class TaskQualityDetail(BaseModel):
    task: TaskQuality
    scene_id: int
    part: PartPayload
    demonstrations: list[DemonstrationQuality]
    experts: list[ExpertPublic]


class WorkerQuality(BaseModel):
    """A worker's demonstrations: how far from each task's consensus (median DTW-MT), how
    many left the seed as it was, how long each took; on gold tasks, how far from the
    expert."""

    id: int
    name: str
    marketplace: str
    demonstrations: int
    rejected: int
    median_dtw_mt: float | None
    unchanged_seed_share: float | None
    median_duration_s: float | None
    gold_demonstrations: int
    median_dtw_mt_to_expert: float | None
    flagged: bool
    flag_reason: str | None


class WorkersQualityPublic(BaseModel):
    data: list[WorkerQuality]
    count: int


class ReviewIn(Strict):
    """Accept or reject; a rejection needs its ``reason`` (kept with the demonstration)."""

    review: Review
    reason: str | None = Field(default=None, min_length=1, max_length=1000)


class ReviewedPublic(BaseModel):
    review: Review
    changed: int = Field(description="demonstrations whose review changed")


class FlagIn(Strict):
    flagged: bool
    reason: str | None = Field(default=None, max_length=1000)


# -- accounts ---------------------------------------------------------------------------------
class AdminCreate(Strict):
    """A new admin; without ``password`` one is made and shown once in the answer."""

    username: str = Field(
        min_length=1,
        max_length=100,
        description="letters, digits, '_', '.', '@', '-'; unique regardless of case; not a "
        "reserved name (server.services.names)",
    )
    role: AdminRole = "labeller"
    password: str | None = Field(default=None, min_length=1, max_length=200)


class AdminCreated(BaseModel):
    admin: AdminPublic
    password: str | None = Field(description="the generated password (shown only this once)")


class AdminUpdate(Strict):
    role: AdminRole | None = None
    active: bool | None = None


# -- studies ------------------------------------------------------------------------------------
StudyStatus = Literal["active", "paused"]
LinkKind = Literal["invite", "mturk", "prolific"]
StepId = Annotated[int, Field(ge=1, le=2_147_483_647)]
Target = Annotated[int, Field(ge=1, le=100_000)]
#: The share of a session's tasks that must have a stored demonstration before it
#: completes (0.8: 8 of 10; up to 2 may be skipped).
DemonstratedShare = Annotated[float, Field(ge=0, le=1, allow_inf_nan=False)]


class StudyTaskIn(Strict):
    """A (part, instruction) of the study (a manual step's id) and its own target
    (default: the study's ``target_per_task``)."""

    step_id: StepId
    target: Target | None = None


class StudyCreate(Strict):
    """A study: ``name`` is what its links and exports call it."""

    name: ExternalId
    title: str = Field(default="", max_length=200)
    tasks: list[StudyTaskIn] = Field(min_length=1, max_length=10_000)
    target_per_task: Target | None = Field(
        default=None, description="default: the settings' target_demonstrations_per_task"
    )
    session_size: int | None = Field(
        default=None, ge=1, le=100, description="assignments a session; default: the settings'"
    )
    tutorial_step_id: StepId | None = Field(
        default=None, description="the tutorial's task; default: the platform's tutorial"
    )
    completion_code: str | None = Field(
        default=None,
        pattern=r"^[A-Za-z0-9]{4,64}$",
        description="the code Prolific gave the study; default: one derived for it",
    )
    min_demonstrated_share: DemonstratedShare | None = Field(
        default=None,
        description="share of a session's tasks that need a stored demonstration before it "
        "completes (skips count up to the rest); default: the settings' "
        "completion_min_demonstrated_share",
    )


class StudyUpdate(Strict):
    """Only the fields given change (``null`` restores a default)."""

    title: str | None = Field(default=None, max_length=200)
    tasks: list[StudyTaskIn] | None = Field(default=None, min_length=1, max_length=10_000)
    target_per_task: Target | None = None
    session_size: int | None = Field(default=None, ge=1, le=100)
    tutorial_step_id: StepId | None = None
    completion_code: str | None = Field(default=None, pattern=r"^[A-Za-z0-9]{4,64}$")
    min_demonstrated_share: DemonstratedShare | None = None


class StudyStatusChange(Strict):
    """Pause (its links open no new session) or resume a study."""

    status: StudyStatus


class StudyLinkCreate(Strict):
    """An entry link: a plain ``invite`` (ends with a completion code), an ``mturk``
    ExternalQuestion URL, or a ``prolific`` URL (ends with the completion-code redirect)."""

    kind: LinkKind
    label: str = Field(default="", max_length=200)
    expires_in_days: int | None = Field(
        default=None, ge=1, le=3650, description="invite links only; default: the settings'"
    )


class StudyLinkPublic(BaseModel):
    """``url``: the link's path and query (put the platform's address before it); for
    Prolific with its URL parameters as Prolific writes them, for MTurk without the
    parameters MTurk appends. ``completion_code`` / ``completion_url``: what a Prolific
    study is set up with."""

    id: int
    kind: LinkKind
    label: str
    url: str
    active: bool
    created_at: dt.datetime
    expires_at: dt.datetime | None
    revoked_at: dt.datetime | None
    sessions: int = Field(description="sessions opened through this link")
    completion_code: str | None
    completion_url: str | None


class StudyTaskPublic(BaseModel):
    step_id: int
    object_id: int
    object: str
    manual: str
    step: int
    part: str
    part_label: str | None
    instruction: str
    fold: int | None
    target: int
    demonstrations: int = Field(description="accepted demonstrations submitted in this study")
    rejected: int
    open_assignments: int


class StudyPublic(BaseModel):
    """``every_task``: a study without a task list (one that sessions named before studies
    were set up) serves every task with the platform's target."""

    id: int
    name: str
    title: str
    status: StudyStatus
    every_task: bool
    tasks: int
    session_size: int
    target_per_task: int
    tutorial_step_id: int | None
    tutorial: str | None = Field(description="the tutorial's instruction (None: the default)")
    completion_code: str = Field(description="what a Prolific study expects back")
    min_demonstrated_share: float = Field(
        description="share of a session's tasks that need a stored demonstration before it "
        "completes (the study's, else the settings' default)"
    )
    min_demonstrations: int = Field(
        description="demonstrations a full session needs to complete (the rest may be skipped)"
    )
    demonstrations: int
    target: int = Field(description="demonstrations wanted in all (its tasks' targets)")
    sessions_started: int
    sessions_completed: int
    created_at: dt.datetime


class StudiesPublic(BaseModel):
    data: list[StudyPublic]
    count: int


class StudyDetail(StudyPublic):
    task_list: list[StudyTaskPublic]
    links: list[StudyLinkPublic]


class FoldProgress(BaseModel):
    fold: int | None
    tasks: int
    demonstrations: int
    target: int


class DayProgress(BaseModel):
    day: dt.date
    demonstrations: int
    sessions_started: int
    sessions_completed: int


class StudyProgress(BaseModel):
    """Demonstrations per task against target, per fold, per day; sessions started and
    completed; the median time per assignment (seconds, task assignments)."""

    study_id: int
    demonstrations: int
    target: int
    sessions_started: int
    sessions_completed: int
    median_duration_s: float | None
    tasks: list[StudyTaskPublic]
    folds: list[FoldProgress]
    days: list[DayProgress]


# -- expert demonstrations --------------------------------------------------------------------
ExpertStart = Literal["consensus", "neutral"]


class ExpertTaskPayload(BaseModel):
    """What the editor's expert mode opens: the task's scene (admin route), part, manual,
    and the trajectory it starts from (``start``: the crowd consensus τ*, or a neutral
    approach when asked or when the task has no consensus yet)."""

    step_id: int
    object_id: int
    object: str
    instruction: str
    scene_id: int
    scene: SceneRef
    part: PartPayload
    manual: ManualPublic
    start: ExpertStart
    start_demonstration_id: int | None = Field(description="the consensus demonstration")
    seed: SeedPublic
    limits: LimitsPublic
    experts: list[ExpertPublic] = Field(description="expert demonstrations of it so far")


class ExpertDemonstrationCreate(Strict):
    idempotency_key: IdempotencyKey
    waypoints: SubmittedWaypoints
    start: ExpertStart
    duration_s: Finite | None = Field(default=None, ge=0)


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
    """A transferred trajectory, with what a robot needs to refuse a doubtful one."""

    rank: int
    score: float = Field(description="the model's score; higher is better")
    agreement: float | None = Field(
        description="how sure the model is of the task: the share of its next best "
        "trajectories (of its best five) that demonstrate the same (part, instruction) as "
        "this one, 0..1 (None where the sources are unknown)"
    )
    source_part_distance_m: float | None = Field(
        description="how far the demonstrated part's shape is from the asked one's: the "
        "symmetric mean nearest-point distance of the two clouds in the part frame, metres "
        "(None where the source part is unknown)"
    )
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
    """What the job's handler last reported; the fields below are the common ones, and a
    handler's other details come as they are."""

    model_config = ConfigDict(extra="allow")

    phase: str | None = None
    percent: float | None = None
    fold: int | None = None
    model: str | None = None
    epoch: int | None = None
    epochs: int | None = None
    step: int | None = None
    steps: int | None = None
    message: str | None = None


class SkippedRow(BaseModel):
    """A demonstration a job could not use, and why; ``step_id``: its task (the review
    page ``#/quality/tasks/<step_id>``), None when the demonstration is gone."""

    demonstration: int
    source: Literal["crowd", "expert"] = "crowd"
    reason: str
    step_id: int | None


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
    priority: int = Field(
        description="claim order, lower first: 0 a segmentation, 1 an evaluation, 2 a retrain"
    )
    claimed_by: str | None
    claimed_at: dt.datetime | None
    lease_until: dt.datetime | None
    finished_at: dt.datetime | None
    created_at: dt.datetime
    skipped: list[SkippedRow] = Field(
        description="the demonstrations it skipped (``result.skipped``, while it runs "
        "``progress.skipped``), with their tasks",
    )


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


class ModelChange(Strict):
    """Why an owner promotes or rolls back by hand (kept in the audit log)."""

    reason: str | None = Field(default=None, min_length=1, max_length=500)


class ApiKeyCreate(Strict):
    name: str = Field(
        min_length=1,
        max_length=100,
        description="letters, digits, spaces, '_', '.', ':', '@', '-'; a visible character "
        "first and last; not a reserved name (server.services.names)",
    )


class ApiKeyPublic(BaseModel):
    """A robot's API key: ``prefix`` is its first characters (the rest is never shown)."""

    id: int
    name: str
    prefix: str
    created_at: dt.datetime
    revoked_at: dt.datetime | None
    last_used_at: dt.datetime | None = Field(
        description="when a robot last authenticated with it (to the minute); null: never"
    )


class ApiKeyCreated(ApiKeyPublic):
    key: str = Field(description="the key itself: shown this once, stored hashed")


class ApiKeysPublic(BaseModel):
    data: list[ApiKeyPublic]
    count: int
