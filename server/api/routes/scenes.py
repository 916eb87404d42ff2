import tempfile
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, BinaryIO

from fastapi import APIRouter, File, Form, Query, Request, Response, UploadFile, status

from server import schemas
from server.api.deps import AdminUser, BlobsDep, OwnerUser, RowId, SessionDep, SettingsDep
from server.api.responses import PLY_RESPONSES, ply_response
from server.config import Settings
from server.errors import RateLimitedError, TooLargeError
from server.services import catalog, deletions, payloads, scenes

router = APIRouter(prefix="/admin/scenes", tags=["admin"])
#: Bytes copied at a time from the request's spooled body to the upload's file.
COPY_CHUNK = 1024 * 1024
#: Seconds a second uploader is told to wait while the process reads another scene.
READING_RETRY_S = 10
_slots_lock = threading.Lock()


@contextmanager
def _reading_slot(request: Request, settings: Settings) -> Iterator[None]:
    """One of ``scene_uploads_at_once`` per process, else 429: a scene being read holds a
    request slot and a few hundred MB; a second one waits outside, not inside."""
    with _slots_lock:
        slots = getattr(request.app.state, "scene_reads", None)
        if slots is None:
            slots = threading.BoundedSemaphore(settings.scene_uploads_at_once)
            request.app.state.scene_reads = slots
    if not slots.acquire(blocking=False):
        raise RateLimitedError(
            "another scene upload is being read; send this one again in a few seconds",
            retry_after_s=READING_RETRY_S,
        )
    try:
        yield
    finally:
        slots.release()


@contextmanager
def _on_disk(stream: BinaryIO, limit: int) -> Iterator[Path]:
    """The uploaded file copied to a temporary file (a chunk at a time, at most ``limit``
    bytes, else 413), removed afterwards: the reader then never holds it whole."""
    with tempfile.TemporaryDirectory(prefix="robobarista-upload-") as folder:
        path = Path(folder) / "scene"
        with path.open("wb") as out:
            copied = 0
            while chunk := stream.read(COPY_CHUNK):
                copied += len(chunk)
                if copied > limit:
                    raise TooLargeError(f"the scene file is over the limit of {limit} bytes")
                out.write(chunk)
        yield path


@router.post("", status_code=status.HTTP_201_CREATED)
def upload_scene(
    request: Request,
    db: SessionDep,
    blobs: BlobsDep,
    settings: SettingsDep,
    admin: AdminUser,
    file: Annotated[UploadFile, File(description="PLY, PCD or x,y,z[,r,g,b] text")],
    object: Annotated[str, Form(min_length=1, max_length=100, description="the new object")],
    up: Annotated[
        scenes.UpHint,
        Form(description="camera: one depth frame (y down); z: about z up; auto: guess"),
    ] = "auto",
) -> schemas.SceneUploadPublic:
    """A scan of a new appliance: read (invalid points dropped and counted; more than
    ``max_scene_points`` downsampled to that many, the scene says from how many), its
    support plane found (the world frame z up), stored as a new object's scene; its
    supervoxels are queued as a ``scene.segment`` job. A bad file is a 4xx naming the
    problem; an upload over the admin's quota 403; one while another is read 429.

    Runs in the server's thread pool (a sync route), never on the event loop."""
    scenes.check_object_name(db=db, name=object)
    scenes.check_quota(db=db, settings=settings, admin=admin)
    with (
        _reading_slot(request, settings),
        _on_disk(file.file, settings.max_scene_upload_bytes) as path,
    ):
        obj = scenes.add_scene(
            db=db,
            blobs=blobs,
            settings=settings,
            data=path,
            filename=file.filename or "upload",
            object_name=object,
            admin=admin,
            up=up,
        )
    return schemas.SceneUploadPublic(
        scene=scenes.scene_detail(db=db, blobs=blobs, settings=settings, scene_id=obj.scene_id),
        object=catalog.object_public(db=db, obj=obj),
    )


@router.delete("/{scene_id}", status_code=status.HTTP_204_NO_CONTENT)
def delete_scene(scene_id: RowId, db: SessionDep, blobs: BlobsDep, owner: OwnerUser) -> None:
    """Delete a scene and its objects (owners; audited); 409 naming why when one of them
    has demonstrations or tasks. Blobs no other row holds leave the blob store."""
    deletions.delete_scene(db=db, blobs=blobs, scene_id=scene_id, admin=owner)


@router.get("/{scene_id}")
def read_scene(
    scene_id: RowId, db: SessionDep, blobs: BlobsDep, settings: SettingsDep, _admin: AdminUser
) -> schemas.SceneDetail:
    """A scene: its size, bounds (world frame), source file, plane and supervoxels."""
    return scenes.scene_detail(db=db, blobs=blobs, settings=settings, scene_id=scene_id)


@router.put("/{scene_id}/plane")
def change_plane(
    scene_id: RowId,
    body: schemas.PlaneChange,
    db: SessionDep,
    blobs: BlobsDep,
    settings: SettingsDep,
    admin: AdminUser,
) -> schemas.SceneDetail:
    """Flip the world's up, re-estimate the plane near a hint, or set it (world frame)."""
    scenes.set_plane(db=db, blobs=blobs, scene_id=scene_id, change=body, admin=admin)
    return scenes.scene_detail(db=db, blobs=blobs, settings=settings, scene_id=scene_id)


@router.post("/{scene_id}/segmentation", status_code=status.HTTP_202_ACCEPTED)
def segment(
    scene_id: RowId, db: SessionDep, blobs: BlobsDep, settings: SettingsDep, admin: AdminUser
) -> schemas.SceneDetail:
    """Queue the scene's supervoxel over-segmentation (a background job)."""
    scenes.queue_segmentation(db=db, scene_id=scene_id, admin=admin)
    return scenes.scene_detail(db=db, blobs=blobs, settings=settings, scene_id=scene_id)


@router.get("/{scene_id}/labels")
def read_labels(
    scene_id: RowId,
    db: SessionDep,
    blobs: BlobsDep,
    settings: SettingsDep,
    _admin: AdminUser,
    lod: Annotated[int, Query(ge=0, le=10)] = 0,
) -> schemas.SceneLabels:
    """The supervoxel of each point of ``scene.ply?lod=``, the adjacency, the parts."""
    return scenes.scene_labels(db=db, blobs=blobs, settings=settings, scene_id=scene_id, lod=lod)


@router.get(
    "/{scene_id}/scene.ply",
    response_class=Response,
    responses=PLY_RESPONSES,
)
def read_scene_ply(
    scene_id: RowId,
    db: SessionDep,
    blobs: BlobsDep,
    settings: SettingsDep,
    _admin: AdminUser,
    lod: Annotated[int, Query(ge=0, le=10)] = 0,
) -> Response:
    scene = scenes.get_scene(db=db, scene_id=scene_id)
    body = payloads.scene_ply_gz(blobs=blobs, settings=settings, scene=scene, lod=lod)
    return ply_response(body)
