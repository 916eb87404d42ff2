from typing import Annotated

from fastapi import APIRouter, File, Form, Query, Response, UploadFile, status

from server import schemas
from server.api.deps import AdminUser, BlobsDep, RowId, SessionDep, SettingsDep
from server.api.responses import PLY_RESPONSES, ply_response
from server.services import catalog, payloads, scenes

router = APIRouter(prefix="/admin/scenes", tags=["admin"])


@router.post("", status_code=status.HTTP_201_CREATED)
def upload_scene(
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
    """A scan of a new appliance: read (invalid points dropped and counted), its support
    plane found (the world frame z up), stored as a new object's scene; its supervoxels
    are queued as a ``scene.segment`` job. A bad file is a 4xx naming the problem."""
    obj = scenes.add_scene(
        db=db,
        blobs=blobs,
        settings=settings,
        data=file.file.read(),
        filename=file.filename or "upload",
        object_name=object,
        admin=admin,
        up=up,
    )
    return schemas.SceneUploadPublic(
        scene=scenes.scene_detail(db=db, blobs=blobs, settings=settings, scene_id=obj.scene_id),
        object=catalog.object_public(db=db, obj=obj),
    )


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
