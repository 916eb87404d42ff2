from fastapi import APIRouter, status

from robobarista_core.dataset.model import PART_CLASSES
from server import schemas
from server.api.deps import AdminUser, BlobsDep, RowId, SessionDep
from server.services import catalog, manuals, parts

router = APIRouter(prefix="/admin", tags=["admin"])


@router.get("/part-classes")
def read_part_classes(_admin: AdminUser) -> schemas.PartClassesPublic:
    """The part classes to label parts with (any other label is free text)."""
    return schemas.PartClassesPublic(data=list(PART_CLASSES), count=len(PART_CLASSES))


@router.patch("/parts/{part_id}")
def update_part(
    part_id: RowId, body: schemas.PartUpdate, db: SessionDep, blobs: BlobsDep, admin: AdminUser
) -> schemas.PartPublic:
    """Change a part's label, joint, or (while no trajectory uses it) its supervoxels."""
    part = parts.update_part(db=db, blobs=blobs, part_id=part_id, body=body, admin=admin)
    uses = parts.part_uses(db=db, part_id=part.id)
    return catalog.part_public(
        part, uses["crowd demonstration(s)"] + uses["expert demonstration(s)"]
    )


@router.delete("/parts/{part_id}", status_code=status.HTTP_204_NO_CONTENT)
def delete_part(part_id: RowId, db: SessionDep, admin: AdminUser) -> None:
    """Delete a part no manual step or demonstration uses."""
    parts.delete_part(db=db, part_id=part_id, admin=admin)


@router.put("/manuals/{manual_id}")
def save_manual(
    manual_id: RowId, body: schemas.ManualWrite, db: SessionDep, admin: AdminUser
) -> schemas.ManualSaved:
    """Save a manual's steps; one that demonstrations or assignments use gets a new
    version (the old one is retired, kept with its demonstrations)."""
    manual, versioned = manuals.update_manual(db=db, manual_id=manual_id, body=body, admin=admin)
    names = {m.id: m.name for m in manual.object.manuals}
    counts = catalog.step_demonstration_counts(db=db, object_id=manual.object_id)
    message = (
        f"saved as {manual.name} (version {manual.version}): the old version keeps its "
        "demonstrations and is no longer served"
        if versioned
        else f"{manual.name} saved"
    )
    return schemas.ManualSaved(
        manual=catalog.manual_detail(manual, counts, names), versioned=versioned, message=message
    )


@router.delete("/manuals/{manual_id}")
def delete_manual(manual_id: RowId, db: SessionDep, admin: AdminUser) -> schemas.Message:
    """Delete a manual nothing uses; retire one that is used (kept, no longer served)."""
    return schemas.Message(message=manuals.delete_manual(db=db, manual_id=manual_id, admin=admin))
