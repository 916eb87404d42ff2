from typing import Annotated

from fastapi import APIRouter, Query, Response

from server import schemas
from server.api.deps import AdminUser, BlobsDep, RowId, SessionDep, SettingsDep
from server.api.responses import PLY_RESPONSES, ply_response
from server.services import catalog, payloads

router = APIRouter(prefix="/admin/scenes", tags=["admin"])


@router.get("/{scene_id}")
def read_scene(
    scene_id: RowId, db: SessionDep, blobs: BlobsDep, settings: SettingsDep, _admin: AdminUser
) -> schemas.SceneDetail:
    """A scene: its size, bounds (world frame), levels of detail and the objects in it."""
    return catalog.scene_detail(db=db, blobs=blobs, settings=settings, scene_id=scene_id)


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
    scene = catalog.get_scene(db=db, scene_id=scene_id)
    body = payloads.scene_ply_gz(blobs=blobs, settings=settings, scene=scene, lod=lod)
    return ply_response(body)
