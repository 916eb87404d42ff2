"""The one configuration object of the server, read from ``ROBOBARISTA_*`` variables.

Nothing else in the server reads ``os.environ``. Alembic's ``env.py`` uses it too.

The secret key signs every token (worker, admin, invite, CSRF). Without
``ROBOBARISTA_SECRET_KEY`` the first start generates a random key and keeps it in
``data_dir/secret_key`` (mode 0600), in every environment; ``Settings.signing_key()``
gives the one in force. No key ships in the code: the old placeholder is refused.
"""

from __future__ import annotations

import ipaddress
import math
import os
import secrets
import stat
import threading
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any, Literal

from limits import parse_many
from pydantic import Field, SecretStr, ValidationInfo, field_validator, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict
from zxcvbn import zxcvbn

from robobarista_core.learning.registry import RECOMMENDED_MODEL

#: The placeholder secret of old versions and of many templates; refused everywhere.
PLACEHOLDER_SECRET = "changethis"
#: Where the generated secret key is kept, inside ``data_dir``.
SECRET_KEY_FILE = "secret_key"
#: The shortest secret key production accepts, in bytes (256 bits of a random key).
MIN_SECRET_BYTES = 32
#: Below this estimated entropy (bits, ``estimated_entropy_bits``) a secret key is
#: refused in production; a random 32-byte key has about 140.
MIN_SECRET_ENTROPY_BITS = 100
#: The shortest password an admin account may have (in every environment).
MIN_PASSWORD_LENGTH = 12
#: Fewer guesses than 10^this (zxcvbn's estimate, its score 3: "safely unguessable"
#: online, and with Argon2 hashes offline too) and an admin password is refused.
MIN_PASSWORD_GUESSES_LOG10 = 8
#: The MTurk worker sites that frame the editor (ExternalQuestion), by default.
MTURK_WORKER_SITES = (
    "https://worker.mturk.com",
    "https://workersandbox.mturk.com",
    "https://www.mturk.com",
)


#: How much of a text zxcvbn rates (its own limit).
_ZXCVBN_MAX_CHARS = 72
#: zxcvbn keeps the user inputs of a call in a module global: one call at a time.
_zxcvbn_lock = threading.Lock()


@dataclass(frozen=True)
class Guessability:
    """zxcvbn's verdict on a text: log10 of the guesses it needs, and why it is weak."""

    guesses_log10: float
    warning: str
    suggestions: tuple[str, ...]
    uses_user_inputs: bool


def _zxcvbn(text: str, user_inputs: Sequence[str]) -> Guessability:
    with _zxcvbn_lock:
        verdict = zxcvbn(text, user_inputs=list(user_inputs), max_length=_ZXCVBN_MAX_CHARS)
    return Guessability(
        guesses_log10=float(verdict["guesses_log10"]),
        warning=str(verdict["feedback"]["warning"] or ""),
        suggestions=tuple(str(s) for s in verdict["feedback"]["suggestions"]),
        uses_user_inputs=any(
            m.get("dictionary_name") == "user_inputs" for m in verdict["sequence"]
        ),
    )


def estimated_entropy_bits(text: str, user_inputs: Sequence[str] = ()) -> float:
    """log2 of the guesses zxcvbn (Dropbox's estimator, maintained on PyPI) needs for
    ``text``: it knows dictionaries of common passwords, names and words, keyboard
    patterns, sequences ("abcdef", "0123"), repeats ("changethis" × 3), dates, l33t
    substitutions and ``user_inputs`` (e.g. the user name). Only the first 72 characters
    (zxcvbn's limit) are judged: a random key has about 400 bits in them, and a key whose
    start is guessable is refused however it goes on."""
    return _zxcvbn(text[:_ZXCVBN_MAX_CHARS], user_inputs).guesses_log10 * math.log2(10)


def secret_problem(secret: str) -> str | None:
    """Why ``secret`` is too weak to sign tokens in production, or None."""
    size = len(secret.encode())
    if size < MIN_SECRET_BYTES:
        return f"is {size} bytes long; at least {MIN_SECRET_BYTES} are needed"
    bits = estimated_entropy_bits(secret)
    if bits < MIN_SECRET_ENTROPY_BITS:
        return (
            f"is guessable (about {bits:.0f} bits by zxcvbn's estimate, below "
            f"{MIN_SECRET_ENTROPY_BITS}: words, sequences or repeats); use a random value"
        )
    return None


def password_problem(password: str, username: str) -> str | None:
    """Why ``password`` may not be the password of the admin ``username``, or None:
    too short, or guessable by zxcvbn's estimate (a common password, a repeat, a
    sequence, words of its dictionaries, the user name)."""
    if len(password) < MIN_PASSWORD_LENGTH:
        return f"must be at least {MIN_PASSWORD_LENGTH} characters (got {len(password)})"
    if is_placeholder(password):
        return f"is the placeholder {PLACEHOLDER_SECRET!r}"
    verdict = _zxcvbn(password[:_ZXCVBN_MAX_CHARS], [username])
    if verdict.guesses_log10 >= MIN_PASSWORD_GUESSES_LOG10:
        return None
    reasons = [verdict.warning.rstrip(".")]
    if verdict.uses_user_inputs:
        reasons.append("it is built on the user name")
    reasons += [suggestion.rstrip(".") for suggestion in verdict.suggestions]
    why = "; ".join(r for r in reasons if r) or "it follows a common pattern"
    return f"is too easy to guess (about 10^{verdict.guesses_log10:.0f} guesses): {why}"


def is_placeholder(secret: str) -> bool:
    return secret.strip().lower() == PLACEHOLDER_SECRET


def generate_secret() -> str:
    """A fresh random secret key (256 bits, URL-safe text)."""
    return secrets.token_urlsafe(MIN_SECRET_BYTES)


@lru_cache(maxsize=64)
def stored_secret(path: Path) -> str:
    """The secret key kept in ``path``, created (mode 0600, atomically) if missing.

    Created by linking a complete temporary file into place, so that two processes
    starting at once agree on one key and none reads a half-written file.
    """
    if not path.exists():
        path.parent.mkdir(parents=True, exist_ok=True)
        temporary = path.with_name(f".{path.name}.{secrets.token_hex(8)}")
        descriptor = os.open(temporary, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        with os.fdopen(descriptor, "w") as handle:
            handle.write(generate_secret() + "\n")
        try:
            os.link(temporary, path)
        except FileExistsError:
            pass  # another process made it first: use theirs
        finally:
            temporary.unlink()
    mode = stat.S_IMODE(path.stat().st_mode)
    if mode & 0o077:
        raise ValueError(
            f"the secret key file {path} is readable by others (mode {mode:o}); "
            f"run: chmod 600 {path}"
        )
    secret = path.read_text().strip()
    problem = secret_problem(secret) or ("is the placeholder" if is_placeholder(secret) else None)
    if problem is not None:
        raise ValueError(f"the secret key in {path} {problem}; delete the file to make a new one")
    return secret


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
    #: Requests inside the app at once (the rest queue on the event loop, where waiting
    #: costs nothing); below the thread and connection pools, see
    #: ``server.main.ConcurrencyLimit``. Few: the handlers share one GIL with the event
    #: loop, and every thread more in it makes each of them, the loop included, wait
    #: longer for it. On the 2-core machine (benchmarks/predict_load.py, 50 robots)
    #: p99 252 ms at 8, 90 ms at 2; throughput is the same.
    max_concurrent_requests: int = Field(default=2, ge=1, le=39)
    #: Signs every token. None: generated at the first start and kept in
    #: ``data_dir/secret_key`` (see :meth:`signing_key`). Several hosts serving one
    #: database must share it (set it, or share the data folder).
    secret_key: SecretStr | None = None
    #: The first owner's name, used only when no admin exists yet; None: a name of its
    #: own for each install (``owner-`` and 6 random characters, printed by ``serve``),
    #: so that no install has the guessable "admin".
    first_admin_username: str | None = Field(
        default=None, description="the first owner's name; default: owner-<random>"
    )
    #: The first admin's password, used only when that account is created; without it
    #: the password is random and printed once by ``serve``.
    first_admin_password: SecretStr | None = None
    cors_origins: list[str] = Field(default_factory=list)
    webapp_dir: Path = Field(
        default=Path(__file__).resolve().parents[1] / "webapp" / "dist",
        description="the built editor (npm run build), served at /",
    )
    #: Swagger UI at /docs (served from the app's own files). None: on, except in
    #: production.
    docs_enabled: bool | None = None

    # -- behind a proxy ------------------------------------------------------------------
    #: The header in which the trusted proxy names the client's address (e.g.
    #: "X-Forwarded-For", "X-Real-IP"). None: the address of the TCP peer is the
    #: client's. Read only from the peers in ``trusted_proxies``; the rightmost
    #: address that is not a trusted proxy wins (the ones before it are the client's
    #: own claims). With it, ``X-Forwarded-Proto: https`` from a trusted proxy counts
    #: as TLS (HSTS, see ``hsts_max_age_s``).
    forwarded_header: str | None = Field(default=None, pattern=r"^[A-Za-z0-9\-]{1,100}$")
    #: Addresses or networks (CIDR) of the proxies whose ``forwarded_header`` is believed.
    trusted_proxies: list[str] = Field(default_factory=lambda: ["127.0.0.1", "::1"])

    # -- browser security ----------------------------------------------------------------
    #: Sites that may frame the editor besides itself (CSP frame-ancestors): the
    #: marketplaces' worker sites (an MTurk ExternalQuestion is an iframe).
    frame_ancestors: list[str] = Field(default_factory=lambda: list(MTURK_WORKER_SITES))
    #: Strict-Transport-Security max-age on responses to requests that came over TLS
    #: (directly, or per the trusted proxy); 0: never sent.
    hsts_max_age_s: int = Field(default=365 * 24 * 3600, ge=0)

    # -- tokens ------------------------------------------------------------------------
    worker_token_max_age_s: int = Field(default=7 * 24 * 3600, ge=60)
    #: An admin's access token expires this long after it is issued; the dashboard
    #: refreshes it before (``POST /admin/refresh``), up to ``admin_session_max_age_s``
    #: after the sign-in. Sign-out, a new password and disabling revoke every token at once.
    admin_token_max_age_s: int = Field(
        default=30 * 60, ge=60, description="lifetime of an admin access token (seconds)"
    )
    admin_session_max_age_s: int = Field(
        default=12 * 3600,
        ge=60,
        description="refreshes end this long after the sign-in (seconds): sign in again",
    )
    #: A browser that signed in as an admin keeps a device cookie this long: with it, that
    #: account's sign-ins skip the limits others' failures fill (see login_limits_*).
    admin_device_cookie_max_age_days: int = Field(default=180, ge=1, le=3650)
    #: Invite links (plain and personal) expire this many days after they are made,
    #: unless the command or the admin route says otherwise.
    invite_expiry_days: int = Field(default=30, ge=1, le=3650)

    # -- sessions ------------------------------------------------------------------------
    assignments_per_session: int = Field(default=10, ge=1, le=100)
    target_demonstrations_per_task: int = Field(default=10, ge=1)
    #: An open assignment reserves its task this long after the editor's last sign of
    #: activity (loading it, its heartbeat); then the reservation lapses. The worker can
    #: still submit it later; the target counts stored demonstrations.
    assignment_lease_s: int = Field(default=15 * 60, ge=60, le=24 * 3600)
    #: New sessions one client address may open per hour (resuming does not count);
    #: 0: no limit.
    new_sessions_per_address_per_hour: int = Field(default=60, ge=0)
    #: A session completes (gives its code) only when this share of its tasks has a
    #: stored demonstration: skips count up to the rest (0.8 of 10: 8 needed, 2 skips).
    #: A study may set its own; a session keeps the terms it was opened with.
    completion_min_demonstrated_share: float = Field(
        default=0.8,
        ge=0,
        le=1,
        description="share of a session's tasks that need a stored demonstration to complete",
    )

    # -- payloads --------------------------------------------------------------------------
    #: Point budget of the scene PLY at each level of detail, coarse to fine. The editor
    #: shows the coarsest at once, then the finest that keeps both under 1 MB (4k + 60k
    #: points: 0.96 MB before gzip); the target part's own points come whole with the payload.
    scene_lod_points: list[int] = Field(default_factory=lambda: [4_000, 16_000, 60_000])
    part_max_points: int = Field(default=4_000, ge=1)

    # -- demonstration limits ----------------------------------------------------------------
    max_waypoints: int = Field(default=200, ge=2)
    #: A waypoint may lie at most this far (metres) from the part frame origin, per axis.
    workspace_half_extent_m: float = Field(default=1.5, gt=0)
    #: The checks before submitting warn when the gripper (the point between its
    #: fingertips, along the smooth trajectory) never comes this close to the target
    #: part's points (metres).
    near_part_m: float = Field(default=0.03, gt=0, le=1)
    max_duration_s: float = Field(default=4 * 3600, gt=0)
    max_request_bytes: int = Field(default=1_000_000, ge=1_000)

    # -- slow clients and connections (server.connections, under ``serve``) ------------------
    read_idle_timeout_s: float = Field(
        default=5.0,
        gt=0,
        le=600,
        description="the longest silence between bytes of a request's head or body; then "
        "408 and the connection is closed",
    )
    header_timeout_s: float = Field(
        default=10.0,
        gt=0,
        le=600,
        description="a request's head must be complete within this time of its first byte "
        "(else 408); a connection that sends nothing is closed after it",
    )
    body_timeout_s: float = Field(
        default=20.0,
        gt=0,
        le=3600,
        description="a request's body must be complete within this time of its head, plus "
        "one second per body_min_rate bytes received (else 408)",
    )
    body_min_rate: int = Field(
        default=10_000,
        ge=0,
        description="each this many bytes of a body received extend its deadline by a "
        "second: a body must come at about this rate on average (10 kB/s: 80 kbit/s); 0: "
        "the deadline is body_timeout_s whatever the size",
    )
    max_connections_per_address: int = Field(
        default=32,
        ge=0,
        description="open connections per TCP peer; more are answered 503 and closed. A "
        "trusted proxy is not bounded when forwarded_header is set (it bounds its "
        "clients); 0: no bound",
    )

    # -- scene uploads (admin) ----------------------------------------------------------------
    #: The largest scene file an admin may upload (the one request allowed over
    #: ``max_request_bytes``); an ascii PLY of a 640×480 frame is about 15 MB.
    max_scene_upload_bytes: int = Field(default=256 * 1024 * 1024, ge=1_000)
    #: The most points a scene keeps: a file with more valid points is downsampled to
    #: this many as it is read (a uniform random subset; a binary PLY is read in chunks,
    #: never whole), and the scene records how many the file had. A 640×480 Kinect frame
    #: is 307 200 points; 2 M points keep the upload near 0.5 GB of memory at most.
    max_scene_points: int = Field(
        default=2_000_000, ge=1, description="points a scene keeps; more are downsampled"
    )
    #: The most points a scene file may declare (413 beyond; the bytes are bounded by
    #: ``max_scene_upload_bytes`` too); None: the reader's own limit
    #: (``robobarista_core.pointcloud_io.DEFAULT_MAX_POINTS``, 10 M).
    max_scene_file_points: int | None = Field(
        default=None, ge=1, description="points a scene file may declare"
    )
    #: Scene uploads that one server process reads at once; another meanwhile is 429
    #: (with Retry-After) rather than a second reader holding a request slot.
    scene_uploads_at_once: int = Field(default=1, ge=1, le=8)
    #: Per admin: the scenes an admin may have uploaded (still stored), and the bytes of
    #: their blobs; an upload over either is refused (403 naming the quota). 0: no limit.
    #: The command line (``robobarista scene add``) has no quota.
    scene_quota_count: int = Field(default=100, ge=0, description="scenes per admin; 0: any")
    scene_quota_bytes: int = Field(
        default=10 * 1024**3, ge=0, description="blob bytes of an admin's scenes; 0: any"
    )

    # -- rate limits ---------------------------------------------------------------------------
    #: Requests per minute per client address (see ``forwarded_header``); 0: no limit.
    rate_limit_per_minute: int = Field(default=1_200, ge=0)
    #: Admin logins (OWASP's device cookies, see server/README.md), in ``limits``
    #: notation; the windows grow, so does the wait. From a browser without a device
    #: cookie of the account (an untrusted device): attempts per client address, failed
    #: attempts per (address, account name) pair, and per account name (existing or
    #: not) over every untrusted device. From a browser with one: only that cookie's own
    #: failures (over them, it counts as untrusted), so others' failures never lock out
    #: the owner's browser.
    login_limits_per_address: str = "20/minute;200/hour"
    login_limits_per_address_account: str = "5/minute;20/hour;50/day"
    login_limits_per_account: str = "10/minute;50/hour;200/day"
    login_limits_per_device: str = "5/minute;20/hour;50/day"
    #: Predictions per robot's API key ("": no limit).
    predict_limits_per_key: str = "600/minute"
    #: Where the counters live: "memory" (this process only), "database" (a table of
    #: the database: every process of a deployment shares it), a Redis URL
    #: ("redis://host:6379", needs the ``redis`` package), or "auto": memory on
    #: SQLite (one process), the database otherwise.
    rate_limit_storage: str = "auto"

    # -- marketplaces ------------------------------------------------------------------------
    mturk_submit_hosts: list[str] = Field(
        default_factory=lambda: ["https://www.mturk.com", "https://workersandbox.mturk.com"]
    )
    prolific_completion_url: str = "https://app.prolific.com/submissions/complete"
    #: One completion code for every Prolific study; None: each study's own code,
    #: derived from the secret key (``robobarista prolific-code STUDY_ID`` prints it).
    prolific_completion_code: SecretStr | None = None

    @field_validator(
        "login_limits_per_address",
        "login_limits_per_address_account",
        "login_limits_per_account",
        "login_limits_per_device",
        "predict_limits_per_key",
    )
    @classmethod
    def _parse_limits(cls, value: str, info: ValidationInfo) -> str:
        if not value and info.field_name == "predict_limits_per_key":
            return value  # no limit
        try:
            parse_many(value)
        except ValueError as error:
            raise ValueError(f"{value!r} is not a rate limit such as '5/minute;20/hour'") from error
        return value

    @field_validator("trusted_proxies")
    @classmethod
    def _networks(cls, values: list[str]) -> list[str]:
        for value in values:
            try:
                ipaddress.ip_network(value, strict=False)
            except ValueError:
                raise ValueError(f"{value!r} is not an IP address or network (CIDR)") from None
        return values

    @field_validator("rate_limit_storage")
    @classmethod
    def _storage(cls, value: str) -> str:
        if value not in ("auto", "memory", "database") and "://" not in value:
            raise ValueError(
                f"{value!r}: rate_limit_storage is 'auto', 'memory', 'database' or a URL "
                "such as redis://host:6379"
            )
        return value

    # -- the learning loop (worker, registry, predictions) -----------------------------------
    #: A retrain job is enqueued when the accepted crowd demonstrations that no
    #: retraining has seen yet reach ``retrain_every`` (by the submission that brings
    #: them there, or by an idle worker), or when the first of them is older than
    #: ``retrain_after_s`` (by an idle worker, which looks every ``worker_idle_s``).
    retrain_every: int = Field(default=20, ge=1)
    retrain_after_s: float = Field(default=3600.0, gt=0)
    worker_idle_s: float = Field(default=10.0, gt=0)
    #: What a retrain job trains (unless its payload says otherwise): a registry name,
    #: its configuration preset ("default", or "quick": the model's small budgets) and
    #: options of that model over the preset (JSON), e.g. {"epochs": 10}. The default is
    #: the library's recommended model, the best on real crowd data.
    retrain_model: str = RECOMMENDED_MODEL
    retrain_preset: Literal["default", "quick"] = "default"
    retrain_config: dict[str, Any] = Field(default_factory=dict)
    #: The promotion guard (server/services/promotion.py): a candidate is promoted
    #: unless, paired task by task with the serving model, it is worse beyond noise: the
    #: one-sided ``promotion_level`` bound of its accuracy difference below
    #: ``-promotion_tolerance`` points, or that of its per-instruction DTW-MT difference
    #: above ``promotion_dtw_tolerance`` (a paired bootstrap of ``promotion_resamples``).
    promotion_tolerance: float = Field(default=1.0, ge=0)
    promotion_dtw_tolerance: float = Field(default=0.5, ge=0)
    promotion_level: float = Field(default=0.95, gt=0.5, lt=1.0)
    promotion_resamples: int = Field(default=2000, ge=100, le=100_000)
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
    def _session_outlives_token(self) -> Settings:
        if self.admin_session_max_age_s < self.admin_token_max_age_s:
            raise ValueError(
                f"admin_session_max_age_s ({self.admin_session_max_age_s}) must be at least "
                f"admin_token_max_age_s ({self.admin_token_max_age_s})"
            )
        return self

    @model_validator(mode="after")
    def _refuse_weak_secrets(self) -> Settings:
        if self.secret_key is not None:
            key = self.secret_key.get_secret_value()
            if is_placeholder(key):
                raise ValueError(
                    f"ROBOBARISTA_SECRET_KEY is the placeholder {PLACEHOLDER_SECRET!r}, which "
                    "anyone can sign tokens with; unset it (a random key is then generated "
                    "and kept in the data folder) or set a random value"
                )
            problem = secret_problem(key)
            if problem is not None and self.environment == "production":
                raise ValueError(
                    f"ROBOBARISTA_SECRET_KEY {problem} (production); e.g. python -c "
                    "'import secrets; print(secrets.token_urlsafe(32))'"
                )
        if self.first_admin_password is not None:
            password = self.first_admin_password.get_secret_value()
            weak = password_problem(password, self.first_admin_username or "")
            if weak is not None:
                raise ValueError(
                    f"ROBOBARISTA_FIRST_ADMIN_PASSWORD {weak} (unset it: a random password "
                    "is then printed once)"
                )
        code = self.prolific_completion_code
        if code is not None and len(code.get_secret_value().strip()) < 6:
            raise ValueError("ROBOBARISTA_PROLIFIC_COMPLETION_CODE must be at least 6 characters")
        return self

    def signing_key(self) -> str:
        """The secret key that signs tokens: the one set, else the one kept in the data
        folder (generated at the first call)."""
        if self.secret_key is not None:
            return self.secret_key.get_secret_value()
        return stored_secret(self.secret_key_path.resolve())

    @property
    def secret_key_path(self) -> Path:
        return self.data_dir / SECRET_KEY_FILE

    @property
    def docs_served(self) -> bool:
        return (
            self.docs_enabled if self.docs_enabled is not None else self.environment != "production"
        )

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
