"""The one configuration object of the server, read from ``ROBOBARISTA_*`` variables.

Nothing else in the server reads ``os.environ``. Alembic's ``env.py`` uses it too.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Any, Literal

from pydantic import Field, SecretStr, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

#: Secrets that ship in the code; refused unless ``environment == "development"``.
DEFAULT_SECRET = "changethis"


class Settings(BaseSettings):
    """Server settings. Every field can be set as ``ROBOBARISTA_<NAME>`` (upper case)."""

    model_config = SettingsConfigDict(env_prefix="ROBOBARISTA_", extra="ignore")

    environment: Literal["development", "test", "production"] = "development"
    data_dir: Path = Field(default=Path("data"), description="holds the SQLite file and blobs")
    database_url: str | None = Field(
        default=None, description="SQLAlchemy URL; default: a SQLite file (WAL) in data_dir"
    )
    blob_dir: Path | None = Field(default=None, description="default: data_dir/blobs")
    #: Database connections per process: at most pool + overflow requests use it at once
    #: (uvicorn runs handlers in a pool of 40 threads).
    db_pool_size: int = Field(default=20, ge=1)
    db_max_overflow: int = Field(default=20, ge=0)
    #: Requests inside the app at once (the rest queue); below the thread and
    #: connection pools, see ``server.main.ConcurrencyLimit``. Few: the handlers share
    #: one GIL, and more threads in it only add switching (benchmarks/api_load.py:
    #: ~110 requests/s at 32, ~125 at 3-8 on the 2-core machine).
    max_concurrent_requests: int = Field(default=8, ge=1, le=39)
    secret_key: SecretStr = SecretStr(DEFAULT_SECRET)
    first_admin_username: str = "admin"
    #: The first admin's password, used only when that account is created; without it
    #: the password is random and printed once by ``serve``.
    first_admin_password: SecretStr | None = None
    cors_origins: list[str] = Field(default_factory=list)
    webapp_dir: Path = Field(
        default=Path(__file__).resolve().parents[1] / "webapp" / "dist",
        description="the built editor (npm run build), served at /",
    )

    # -- tokens ------------------------------------------------------------------------
    worker_token_max_age_s: int = Field(default=7 * 24 * 3600, ge=60)
    admin_token_max_age_s: int = Field(default=12 * 3600, ge=60)

    # -- sessions ------------------------------------------------------------------------
    assignments_per_session: int = Field(default=10, ge=1, le=100)
    target_demonstrations_per_task: int = Field(default=10, ge=1)
    assignment_ttl_s: int = Field(default=2 * 3600, ge=60)

    # -- payloads --------------------------------------------------------------------------
    #: Point budget of the scene PLY at each level of detail, coarse to fine.
    scene_lod_points: list[int] = Field(default_factory=lambda: [4_000, 16_000, 64_000])
    part_max_points: int = Field(default=4_000, ge=1)

    # -- demonstration limits ----------------------------------------------------------------
    max_waypoints: int = Field(default=200, ge=2)
    #: A waypoint may lie at most this far (metres) from the part frame origin, per axis.
    workspace_half_extent_m: float = Field(default=1.5, gt=0)
    max_duration_s: float = Field(default=4 * 3600, gt=0)
    max_request_bytes: int = Field(default=1_000_000, ge=1_000)
    #: Requests per minute per caller (bearer token, else client address); 0: no limit.
    rate_limit_per_minute: int = Field(default=1_200, ge=0)

    # -- marketplaces ------------------------------------------------------------------------
    mturk_submit_hosts: list[str] = Field(
        default_factory=lambda: ["https://www.mturk.com", "https://workersandbox.mturk.com"]
    )
    prolific_completion_url: str = "https://app.prolific.com/submissions/complete"
    prolific_completion_code: str = "ROBOBARISTA"

    # -- the learning loop (worker, registry, predictions) -----------------------------------
    #: A retrain job is enqueued with the submission that brings the accepted crowd
    #: demonstrations that no retraining has seen yet to this many.
    retrain_every: int = Field(default=50, ge=1)
    #: What a retrain job trains (unless its payload says otherwise): a registry name,
    #: its configuration preset ("default", or "quick": the model's small budgets) and
    #: options of that model over the preset (JSON), e.g. {"epochs": 10}.
    retrain_model: str = "ours"
    retrain_preset: Literal["default", "quick"] = "default"
    retrain_config: dict[str, Any] = Field(default_factory=dict)
    #: The promotion guard: a candidate is promoted unless its accuracy (%) is lower
    #: than the serving model's by more than this many points, or its per-instruction
    #: DTW-MT higher by more than ``promotion_dtw_tolerance``.
    promotion_tolerance: float = Field(default=1.0, ge=0)
    promotion_dtw_tolerance: float = Field(default=0.5, ge=0)
    #: A claimed job's lease (seconds), renewed by the worker's heartbeat; a job whose
    #: lease expired (its worker died) is claimed again, up to ``job_max_attempts``.
    job_lease_s: float = Field(default=60.0, gt=0)
    job_heartbeat_s: float = Field(default=10.0, gt=0)
    job_max_attempts: int = Field(default=3, ge=1, le=100)
    #: How often an idle worker looks for a job, and a server process for a newly
    #: promoted model version (seconds).
    worker_poll_s: float = Field(default=2.0, gt=0)
    model_poll_s: float = Field(default=2.0, gt=0)
    #: Threads of a worker's training (torch, numba); 1 leaves the other cores to the API.
    worker_threads: int = Field(default=1, ge=1, le=256)
    #: Limits of a prediction request.
    predict_max_points: int = Field(default=20_000, ge=1)
    predict_max_k: int = Field(default=10, ge=1)
    predict_max_batch: int = Field(default=16, ge=1)
    predict_max_instruction_chars: int = Field(default=500, ge=1)
    #: Predictions per minute per API key (in each server process); 0: no limit.
    api_key_rate_limit_per_minute: int = Field(default=600, ge=0)

    @model_validator(mode="after")
    def _heartbeat_within_lease(self) -> Settings:
        if self.job_heartbeat_s >= self.job_lease_s:
            raise ValueError(
                f"job_heartbeat_s ({self.job_heartbeat_s}) must be shorter than job_lease_s "
                f"({self.job_lease_s}): the heartbeat renews the lease before it expires"
            )
        return self

    @model_validator(mode="after")
    def _concurrency_below_connections(self) -> Settings:
        connections = self.db_pool_size + self.db_max_overflow
        if self.max_concurrent_requests > connections:
            raise ValueError(
                f"max_concurrent_requests ({self.max_concurrent_requests}) must not exceed "
                f"db_pool_size + db_max_overflow ({connections}): each request holds a "
                "connection"
            )
        return self

    @model_validator(mode="after")
    def _refuse_default_secrets(self) -> Settings:
        if self.environment == "development":
            return self
        if self.secret_key.get_secret_value() == DEFAULT_SECRET:
            raise ValueError(
                f"secret_key is the default {DEFAULT_SECRET!r}; set ROBOBARISTA_SECRET_KEY "
                f"to a secret value (allowed only when environment is 'development', "
                f"not {self.environment!r})"
            )
        if len(self.secret_key.get_secret_value()) < 16:
            raise ValueError("ROBOBARISTA_SECRET_KEY must be at least 16 characters")
        return self

    @property
    def sqlalchemy_url(self) -> str:
        if self.database_url:
            return self.database_url
        return f"sqlite:///{(self.data_dir / 'robobarista.sqlite3').resolve()}"

    @property
    def blob_path(self) -> Path:
        return self.blob_dir if self.blob_dir is not None else self.data_dir / "blobs"


@lru_cache
def get_settings() -> Settings:
    """The settings of the environment (cached); tests build their own ``Settings``."""
    return Settings()
