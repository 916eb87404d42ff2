from typing import Annotated, Any

from fastapi import APIRouter, File, Form, HTTPException, Request, UploadFile, status
from sqlalchemy import select

from server import models, schemas
from server.api.deps import SessionDep, SettingsDep
from server.api.robots import RobotKey
from server.errors import FieldError, InvalidInputError
from server.pointcloud import PlyError, read_ply
from server.services import predictions
from server.services.predictions import LoadedModel, ServingModel

router = APIRouter(prefix="/predict", tags=["predict"])

#: How long a robot should wait before asking again when no model is serving yet.
RETRY_NO_MODEL_S = 30
RETRY_LOADING_S = 2

RESPONSES: dict[int | str, dict[str, Any]] = {
    401: {"model": schemas.Message, "description": "no API key, or an invalid or revoked one"},
    429: {"model": schemas.Message, "description": "the key's rate limit; see Retry-After"},
    503: {"model": schemas.Message, "description": "no model serves yet; see Retry-After"},
}


def _serving(request: Request) -> ServingModel:
    serving: ServingModel = request.app.state.serving
    return serving


def _loaded(request: Request) -> LoadedModel:
    """The serving model of this process, or 503 with Retry-After and why."""
    serving = _serving(request)
    loaded = serving.current
    if loaded is not None:
        return loaded
    if serving.registered is not None:
        raise HTTPException(
            status_code=status.HTTP_503_SERVICE_UNAVAILABLE,
            detail=f"model version {serving.registered} is being loaded; try again shortly",
            headers={"Retry-After": str(RETRY_LOADING_S)},
        )
    raise HTTPException(
        status_code=status.HTTP_503_SERVICE_UNAVAILABLE,
        detail="no model is serving yet: a worker trains one from the crowd's demonstrations "
        "(see GET /api/v1/predict/status); try again later",
        headers={"Retry-After": str(RETRY_NO_MODEL_S)},
    )


@router.post("", responses=RESPONSES)
def predict(
    body: schemas.PredictCreate, request: Request, settings: SettingsDep, _robot: RobotKey
) -> schemas.PredictionPublic:
    """The top-k trajectories for a part's point cloud and an instruction.

    Points in the part frame, or in the world frame (z up) with ``frame: "world"``:
    then the part frame is computed from them and the trajectories come back in the
    world frame. Each trajectory has its score and the training demonstration it is.
    """
    query = predictions.query_from_json(settings=settings, body=body)
    return predictions.predict(_loaded(request), query)


@router.post("/batch", responses=RESPONSES)
def predict_batch(
    body: schemas.PredictBatchCreate, request: Request, settings: SettingsDep, _robot: RobotKey
) -> schemas.PredictionsPublic:
    """Several (part, instruction)s at once, answered by one model version."""
    if len(body.queries) > settings.predict_max_batch:
        raise InvalidInputError(
            [
                FieldError(
                    ("body", "queries"),
                    f"{len(body.queries)} queries; at most {settings.predict_max_batch}",
                )
            ]
        )
    queries = [
        predictions.query_from_json(settings=settings, body=q, where=("body", "queries", i))
        for i, q in enumerate(body.queries)
    ]
    loaded = _loaded(request)
    data = [predictions.predict(loaded, q) for q in queries]
    return schemas.PredictionsPublic(
        model_version=loaded.version, model=loaded.model_name, data=data, count=len(data)
    )


@router.post("/ply", responses=RESPONSES)
def predict_ply(
    request: Request,
    settings: SettingsDep,
    _robot: RobotKey,
    cloud: Annotated[UploadFile, File(description="the part's points: a PLY, ascii or binary")],
    instruction: Annotated[str, Form(max_length=10_000)],
    k: Annotated[int, Form()] = 1,
    frame: Annotated[schemas.Frame, Form()] = "part",
) -> schemas.PredictionPublic:
    """As ``POST /predict``, the points uploaded as a PLY file (multipart form)."""
    try:
        xyz, rgb = read_ply(cloud.file.read(), max_points=settings.predict_max_points)
    except PlyError as error:
        raise InvalidInputError([FieldError(("body", "cloud"), str(error))]) from None
    query = predictions.make_query(
        settings=settings, xyz=xyz, rgb=rgb, instruction=instruction, frame=frame, k=k
    )
    return predictions.predict(_loaded(request), query)


@router.get("/status")
def read_status(request: Request, db: SessionDep) -> schemas.ServingStatus:
    """Whether this server predicts (no key needed), and the newest retrain job."""
    serving = _serving(request)
    loaded = serving.current
    job = db.scalar(
        select(models.Job).where(models.Job.kind == "retrain").order_by(models.Job.id.desc())
    )
    retrain = (
        None
        if job is None
        else schemas.RetrainStatus(
            job_id=job.id,
            status=job.status,
            phase=job.progress.get("phase"),
            percent=job.progress.get("percent"),
        )
    )
    if loaded is not None:
        state, message = "serving", f"model version {loaded.version} ({loaded.model_name}) serves"
    elif serving.registered is not None:
        state, message = "loading", f"model version {serving.registered} is being loaded"
    else:
        state = "no_model"
        message = "no model yet" + (
            f": retrain job {job.id} is {job.status}" if job is not None else ""
        )
    return schemas.ServingStatus(
        status=state,  # type: ignore[arg-type]
        version=None if loaded is None else loaded.version,
        model=None if loaded is None else loaded.model_name,
        message=message,
        retrain=retrain,
    )
