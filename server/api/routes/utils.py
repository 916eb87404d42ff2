from fastapi import APIRouter
from sqlalchemy import text

from server.api.deps import SessionDep
from server.schemas import Message

router = APIRouter(prefix="/utils", tags=["utils"])


@router.get("/health")
def health(db: SessionDep) -> Message:
    """Liveness and database reachability (used by docker-compose healthchecks)."""
    db.execute(text("SELECT 1"))
    return Message(message="ok")
