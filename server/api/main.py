from fastapi import APIRouter

from server.api.routes import (
    admin,
    admin_sign_in,
    api_keys,
    assignments,
    experts,
    export,
    jobs,
    labelling,
    models,
    objects,
    predict,
    quality,
    scenes,
    sessions,
    studies,
    utils,
)

api_router = APIRouter()
api_router.include_router(utils.router)
api_router.include_router(sessions.router)
api_router.include_router(assignments.router)
api_router.include_router(admin_sign_in.router)
api_router.include_router(admin.router)
api_router.include_router(objects.router)
api_router.include_router(scenes.router)
api_router.include_router(labelling.router)
api_router.include_router(quality.router)
api_router.include_router(export.router)
api_router.include_router(studies.router)
api_router.include_router(experts.router)
api_router.include_router(predict.router)
api_router.include_router(models.router)
api_router.include_router(jobs.router)
api_router.include_router(api_keys.router)
