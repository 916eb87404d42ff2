from typing import Annotated

from fastapi import APIRouter, Query, status

from server import schemas
from server.api.deps import AdminUser, BlobsDep, OwnerUser, RowId, SessionDep
from server.services import catalog, deletions, folds, manuals, parts

router = APIRouter(prefix="/admin", tags=["admin"])


@router.get("/folds")
def read_folds(db: SessionDep, _admin: AdminUser) -> schemas.FoldsPublic:
    data = catalog.list_folds(db=db)
    return schemas.FoldsPublic(data=data, count=len(data))


@router.post("/folds/balance")
def balance_folds(
    body: schemas.FoldBalance, db: SessionDep, owner: OwnerUser
) -> schemas.FoldMovesPublic:
    """Balance folds by accepted crowd demonstrations (objects whose seeds crossed stay)."""
    moves = folds.balance_folds(db=db, only_unassigned=body.only_unassigned, admin=owner)
    return schemas.FoldMovesPublic(data=moves, count=len(moves))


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


@router.delete("/objects/{object_id}", status_code=status.HTTP_204_NO_CONTENT)
def delete_object(object_id: RowId, db: SessionDep, blobs: BlobsDep, owner: OwnerUser) -> None:
    """Delete an object with no demonstrations, and its scene unless another object shares
    it (owners; audited); 409 naming why otherwise."""
    deletions.delete_object(db=db, blobs=blobs, object_id=object_id, admin=owner)


@router.put("/objects/{object_id}/fold")
def change_fold(
    object_id: RowId, body: schemas.FoldChange, db: SessionDep, owner: OwnerUser
) -> schemas.ObjectDetail:
    """Move an object to another fold; refused once seeds crossed between it and another."""
    folds.set_fold(db=db, object_id=object_id, fold=body.fold, admin=owner)
    return catalog.object_detail(db=db, object_id=object_id)


@router.post("/objects/{object_id}/parts", status_code=status.HTTP_201_CREATED)
def create_part(
    object_id: RowId, body: schemas.PartCreate, db: SessionDep, blobs: BlobsDep, admin: AdminUser
) -> schemas.PartPublic:
    """A part from supervoxels of the object's scene: its points, part frame, label, joint."""
    part = parts.create_part(db=db, blobs=blobs, object_id=object_id, body=body, admin=admin)
    return catalog.part_public(part, 0)


@router.post("/objects/{object_id}/manuals", status_code=status.HTTP_201_CREATED)
def create_manual(
    object_id: RowId, body: schemas.ManualWrite, db: SessionDep, admin: AdminUser
) -> schemas.ManualDetail:
    manual = manuals.create_manual(db=db, object_id=object_id, body=body, admin=admin)
    return catalog.manual_detail(manual, {}, {})
