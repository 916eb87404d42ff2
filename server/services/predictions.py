"""Predictions for robots: the serving model of this process, and what it answers.

Each server process holds the serving version's model in memory (:class:`ServingModel`).
A background thread looks at the registry every ``model_poll_s`` seconds (one small
query); when another version serves, it loads that version's artefact off the request
path and swaps it in with one assignment, so a request uses either the old model or
the new one, whole. The last two loaded versions are kept, so a rollback swaps at once.

A query's points are in the part frame, or in the world frame (z up): then the part
frame is computed from them as the core does (``part_frame_from_points``) and the
trajectories are returned in the world frame.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import OrderedDict
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from itertools import chain
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree
from sqlalchemy import select
from sqlalchemy.orm import Session

from robobarista_core.dataset.model import PointCloud
from robobarista_core.learning import TransferModel
from robobarista_core.part_frame import PartFrame, part_frame_from_points
from server import models, schemas
from server.blobstore import BlobStore
from server.config import Settings
from server.errors import FieldError, InvalidInputError
from server.pointcloud import MAX_COORDINATE_M, coordinate_problem, decode_array, downsample_indices
from server.services import registry
from server.services.payloads import waypoints_public
from server.services.trajectories import trajectory_rows

log = logging.getLogger("robobarista.predictions")

Where = tuple[str | int, ...]
FLOAT_MAX = float(np.finfo(np.float64).max)


#: Points of each part kept to measure how far a query's part is from a source's.
PART_SHAPE_POINTS = 256
#: How many of the model's best trajectories vote in a returned one's ``agreement``.
AGREEMENT_OF = 5


@dataclass(frozen=True)
class Source:
    """The training demonstration a pool trajectory is: its row, kind, object, and the
    (part, instruction) task it demonstrates."""

    demonstration_id: int
    kind: str
    object: str
    part_id: int
    task: tuple[int, int | None]


@dataclass(frozen=True)
class LoadedModel:
    """A serving version in memory; ``sources`` maps a trajectory's uuid to its
    demonstration, ``shapes`` a source part's id to a k-d tree of some of its points."""

    version: int
    model_name: str
    model: TransferModel
    sources: dict[str, Source]
    shapes: dict[int, cKDTree] = field(default_factory=dict)


def _sources(db: Session, training: dict[str, Any]) -> dict[str, Source]:
    out: dict[str, Source] = {}
    tables: tuple[tuple[str, Any], ...] = (
        ("crowd", models.CrowdDemonstration),
        ("expert", models.ExpertDemonstration),
    )
    for source, table in tables:
        wanted = set(training.get(f"{source}_ids", []))
        if not wanted:
            continue
        rows = db.execute(
            select(table.id, table.uuid, models.Object.name, table.part_id, table.step_id).join(
                models.Object, table.object_id == models.Object.id
            )
        ).all()
        for row_id, uuid, name, part_id, step_id in rows:
            if row_id in wanted:
                out.setdefault(uuid, Source(row_id, source, name, part_id, (part_id, step_id)))
    return out


def _shapes(db: Session, blobs: BlobStore, part_ids: set[int]) -> dict[int, cKDTree]:
    """A k-d tree of at most :data:`PART_SHAPE_POINTS` part-frame points of each part."""
    rows = db.execute(
        select(models.Part.id, models.Part.points_hash).where(models.Part.id.in_(part_ids))
    ).all()
    shapes = {}
    for part_id, digest in rows:
        shapes[part_id] = part_shape(np.asarray(decode_array(blobs.get(digest)), dtype=np.float64))
    return shapes


def part_shape(xyz: NDArray[np.float64]) -> cKDTree:
    """A k-d tree of at most :data:`PART_SHAPE_POINTS` of a part's points."""
    return cKDTree(xyz[downsample_indices(len(xyz), PART_SHAPE_POINTS)])


def part_distance(query: cKDTree, source: cKDTree) -> float:
    """How far apart two parts' shapes are, in metres: the symmetric mean distance from
    each one's points to the other's nearest (part frame; 0 for the same cloud)."""
    there, _ = source.query(query.data, k=1)
    back, _ = query.query(source.data, k=1)
    return float((there.mean() + back.mean()) / 2)


class ServingModel:
    """The serving model of this process, swapped when another version serves."""

    def __init__(self, *, sessions: Callable[[], Session], blobs: BlobStore, poll_s: float) -> None:
        self.sessions, self.blobs, self.poll_s = sessions, blobs, poll_s
        self.current: LoadedModel | None = None
        #: The version the registry says serves (None: none), as last seen.
        self.registered: int | None = None
        self.error: str | None = None
        self._cache: OrderedDict[int, LoadedModel] = OrderedDict()
        self._refreshing = threading.Lock()  # the poller, and a caller (a test) at once
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def refresh(self) -> None:
        """Look at the registry once; load and swap in the serving version if it changed."""
        with self._refreshing:
            self._refresh()

    def _refresh(self) -> None:
        with self.sessions() as db:
            serving = db.scalar(
                select(models.ModelVersion.id).where(models.ModelVersion.status == "serving")
            )
            self.registered = serving
            if serving is None:
                self.current = None
                return
            if self.current is not None and self.current.version == serving:
                return
            loaded = self._cache.get(serving)
            if loaded is None:
                version = registry.get_version(db=db, version_id=serving)
                started = time.perf_counter()
                model = registry.load_version(blobs=self.blobs, version=version)
                sources = _sources(db, version.training)
                shapes = _shapes(db, self.blobs, {s.part_id for s in sources.values()})
                loaded = LoadedModel(version.id, version.model_name, model, sources, shapes)
                log.info(
                    "model version %s (%s) loaded in %.2f s",
                    version.id,
                    version.model_name,
                    time.perf_counter() - started,
                )
        self._cache[loaded.version] = loaded
        self._cache.move_to_end(loaded.version)
        while len(self._cache) > 2:
            self._cache.popitem(last=False)
        self.current = loaded  # the swap: one assignment
        self.error = None

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                self.refresh()
            except Exception as error:  # keep serving what is loaded; try again later
                self.error = f"{type(error).__name__}: {error}"
                log.exception("cannot load the serving model")
                self._stop.wait(5 * self.poll_s)
                continue
            self._stop.wait(self.poll_s)

    def start(self) -> None:
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="serving-model", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=10)
            self._thread = None


# -- queries -----------------------------------------------------------------------------
@dataclass(frozen=True)
class Query:
    cloud: PointCloud
    instruction: str
    frame: schemas.Frame
    k: int
    viewpoint: tuple[float, float, float]


def make_query(
    *,
    settings: Settings,
    xyz: NDArray[np.float64],
    rgb: NDArray[np.uint8] | None,
    instruction: str,
    frame: schemas.Frame,
    k: int,
    viewpoint: Sequence[float] | None = None,
    where: Where = ("body",),
) -> Query:
    """A checked query, or :class:`InvalidInputError` naming every wrong field."""
    errors: list[FieldError] = []
    n = len(xyz)
    if n == 0:
        errors.append(FieldError((*where, "points"), "no points: the part's cloud is empty"))
    elif n > settings.predict_max_points:
        errors.append(
            FieldError((*where, "points"), f"{n} points; at most {settings.predict_max_points}")
        )
    else:
        problem = coordinate_problem(xyz)
        if problem is not None:
            errors.append(FieldError((*where, "points", problem[0]), problem[1]))
    if viewpoint is not None and coordinate_problem(np.asarray([viewpoint], np.float64)):
        errors.append(
            FieldError(
                (*where, "viewpoint"), f"the viewpoint must lie within ±{MAX_COORDINATE_M:g} m"
            )
        )
    text = instruction.strip()
    if not text:
        errors.append(FieldError((*where, "instruction"), "the instruction is empty"))
    elif len(text) > settings.predict_max_instruction_chars:
        errors.append(
            FieldError(
                (*where, "instruction"),
                f"{len(text)} characters; at most {settings.predict_max_instruction_chars}",
            )
        )
    if not 1 <= k <= settings.predict_max_k:
        errors.append(FieldError((*where, "k"), f"k must be 1..{settings.predict_max_k}, got {k}"))
    if errors:
        raise InvalidInputError(errors)
    point = (0.0, 0.0, 0.0) if viewpoint is None else tuple(float(v) for v in viewpoint)
    return Query(PointCloud.make(xyz, rgb), text, frame, k, point)  # type: ignore[arg-type]


def _bad_row(rows: list[Any]) -> tuple[int, str]:
    """The first row that is not 3 or 6 numbers, and why (after numpy refused the rows)."""
    width = len(rows[0]) if isinstance(rows[0], list) else 0
    for k, row in enumerate(rows):
        if not isinstance(row, list) or len(row) not in (3, 6) or len(row) != width:
            return k, "every point is [x, y, z] or [x, y, z, r, g, b], all of one width"
        if not all(isinstance(v, int | float) and not isinstance(v, bool) for v in row):
            return k, "a point's values must be numbers"
    return 0, "points must be rows of numbers"


def query_from_json(
    *, settings: Settings, body: schemas.PredictCreate, where: Where = ("body",)
) -> Query:
    """A query from JSON rows ``[x, y, z]`` or ``[x, y, z, r, g, b]`` (numbers)."""
    rows = body.points
    table = np.zeros((0, 3))
    if rows:
        width = len(rows[0]) if type(rows[0]) is list else 0
        # rows of one width, 3 or 6, of JSON numbers only (numpy alone would take "1",
        # true and null); then numpy reads them in one pass
        valid = (
            width in (3, 6)
            and set(map(type, rows)) == {list}
            and set(map(len, rows)) == {width}
            and set(map(type, chain.from_iterable(rows))) <= {float, int}
        )
        if not valid:
            k, why = _bad_row(rows)
            raise InvalidInputError([FieldError((*where, "points", k), why)])
        try:
            table = np.fromiter(chain.from_iterable(rows), np.float64, count=width * len(rows))
        except OverflowError:  # an integer beyond a float's range
            k = next(i for i, row in enumerate(rows) if any(abs(v) > FLOAT_MAX for v in row))
            raise InvalidInputError(
                [FieldError((*where, "points", k), "coordinates must be finite numbers")]
            ) from None
        table = table.reshape(-1, width)
    rgb = None
    if table.shape[1] == 6:
        colours = table[:, 3:]
        bad = np.flatnonzero(~((colours >= 0) & (colours <= 255)).all(axis=1))
        if len(bad):
            raise InvalidInputError(
                [FieldError((*where, "points", int(bad[0])), "colours r, g, b must be 0..255")]
            )
        rgb = np.rint(colours).astype(np.uint8)
    return make_query(
        settings=settings,
        xyz=table[:, :3],
        rgb=rgb,
        instruction=body.instruction,
        frame=body.frame,
        k=body.k,
        viewpoint=body.viewpoint,
        where=where,
    )


def _frame_public(frame: PartFrame) -> schemas.PartFramePublic:
    return schemas.PartFramePublic(
        origin=list(frame.origin), rotation=[list(row) for row in frame.rotation]
    )


def predict(loaded: LoadedModel, query: Query) -> schemas.PredictionPublic:
    """The ``k`` best trajectories of the loaded model for one query."""
    frame: PartFrame | None = None
    cloud = query.cloud
    if query.frame == "world":
        frame = part_frame_from_points(cloud.xyz, viewpoint=query.viewpoint)
        cloud = PointCloud.make(frame.points_to_part(cloud.xyz), cloud.rgb)
    ranked = loaded.model.rank(cloud, query.instruction, k=max(query.k, AGREEMENT_OF))
    known = [loaded.sources.get(c.source) for c in ranked]
    votes = [s.task for s in known[:AGREEMENT_OF] if s is not None]
    asked = part_shape(cloud.xyz) if loaded.shapes else None
    trajectories = []
    for rank, (candidate, source) in enumerate(zip(ranked[: query.k], known, strict=False), 1):
        trajectory = candidate.trajectory
        if frame is not None:
            trajectory = frame.trajectory_to_world(trajectory)
        shape = None if source is None else loaded.shapes.get(source.part_id)
        trajectories.append(
            schemas.RankedTrajectory(
                rank=rank,
                score=candidate.score,
                agreement=None
                if source is None or len(votes) < 2
                else (votes.count(source.task) - 1) / (len(votes) - 1),
                source_part_distance_m=None
                if shape is None or asked is None
                else part_distance(asked, shape),
                source=schemas.TrajectorySource(
                    uuid=candidate.source,
                    demonstration_id=None if source is None else source.demonstration_id,
                    source=None if source is None else source.kind,  # type: ignore[arg-type]
                    object=None if source is None else source.object,
                ),
                waypoints=waypoints_public(trajectory_rows(trajectory)),
            )
        )
    return schemas.PredictionPublic(
        model_version=loaded.version,
        model=loaded.model_name,
        frame=query.frame,
        part_frame=None if frame is None else _frame_public(frame),
        trajectories=trajectories,
    )
