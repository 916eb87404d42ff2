from typing import Annotated

from fastapi import APIRouter, Query

from server import schemas
from server.api.deps import AdminUser, RowId, SessionDep
from server.services import catalog

router = APIRouter(prefix="/admin", tags=["admin"])


@router.get("/folds")
def read_folds(db: SessionDep, _admin: AdminUser) -> schemas.FoldsPublic:
    data = catalog.list_folds(db=db)
    return schemas.FoldsPublic(data=data, count=len(data))


@router.get("/objects")
def read_objects(
    db: SessionDep,
    _admin: AdminUser,
    fold: Annotated[int | None, Query(ge=1, le=1000)] = None,
    skip: Annotated[int, Query(ge=0, le=1_000_000)] = 0,
    limit: Annotated[int, Query(ge=1, le=500)] = 100,
) -> schemas.ObjectsPublic:
    data, count = catalog.list_objects(db=db, fold=fold, skip=skip, limit=limit)
    return schemas.ObjectsPublic(data=data, count=count)


@router.get("/objects/{object_id}")
def read_object(object_id: RowId, db: SessionDep, _admin: AdminUser) -> schemas.ObjectDetail:
    """An object with its parts (labels, part frames, joints) and manuals."""
    return catalog.object_detail(db=db, object_id=object_id)
