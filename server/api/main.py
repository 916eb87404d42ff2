from fastapi import APIRouter

from server.api.routes import (
    admin,
    assignments,
    export,
    labelling,
    objects,
    quality,
    scenes,
    sessions,
    utils,
)

api_router = APIRouter()
api_router.include_router(utils.router)
api_router.include_router(sessions.router)
api_router.include_router(assignments.router)
api_router.include_router(admin.router)
api_router.include_router(objects.router)
api_router.include_router(scenes.router)
api_router.include_router(labelling.router)
api_router.include_router(quality.router)
api_router.include_router(export.router)
