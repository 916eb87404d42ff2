from fastapi import APIRouter, status

from server import models, schemas
from server.api.deps import OwnerUser, RowId, SessionDep
from server.services import api_keys

router = APIRouter(prefix="/admin/api-keys", tags=["api-keys"])


def _public(row: models.ApiKey) -> schemas.ApiKeyPublic:
    return schemas.ApiKeyPublic.model_validate(row, from_attributes=True)


@router.get("")
def read_api_keys(db: SessionDep, _owner: OwnerUser) -> schemas.ApiKeysPublic:
    """Robots' API keys (their first characters only), revoked ones included."""
    data = [_public(row) for row in api_keys.list_api_keys(db=db)]
    return schemas.ApiKeysPublic(data=data, count=len(data))


@router.post("", status_code=status.HTTP_201_CREATED)
def create_api_key(
    body: schemas.ApiKeyCreate, db: SessionDep, owner: OwnerUser
) -> schemas.ApiKeyCreated:
    """A new key for a robot: the answer holds the key, shown this once (audited)."""
    row, key = api_keys.create_api_key(db=db, name=body.name, admin=owner)
    return schemas.ApiKeyCreated(**_public(row).model_dump(), key=key)


@router.post("/{key_id}/revoke")
def revoke_api_key(key_id: RowId, db: SessionDep, owner: OwnerUser) -> schemas.ApiKeyPublic:
    """Revoke a key at once: its next request answers 401 (audited)."""
    return _public(api_keys.revoke_api_key(db=db, key_id=key_id, admin=owner))
