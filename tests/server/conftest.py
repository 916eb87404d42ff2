"""Fixtures: a database of each backend (SQLite, a throw-away PostgreSQL), the app.

``backend`` is parametrised over ``sqlite`` and ``postgresql``; a test that takes
``db_url``, ``db`` or ``client`` runs on both. Each test gets its own database,
copied from a template migrated to head with the synthetic dataset imported
(``generate(SynthConfig(objects=8, seed=1))``). PostgreSQL tests are skipped, with
the reason, only when the PostgreSQL binaries are absent (Debian: ``postgresql``).
"""

from __future__ import annotations

import atexit
import shutil
import signal
import sys
import uuid
from collections.abc import Iterator
from pathlib import Path

import pytest
import sqlalchemy as sa
from alembic import command
from alembic.config import Config
from fastapi.testclient import TestClient
from sqlalchemy.orm import Session

from robobarista_core.dataset.model import Dataset
from robobarista_core.learning import TransferModel, create, model_class
from robobarista_core.synth import SynthConfig, generate
from server import models
from server.blobstore import BlobStore
from server.config import Settings
from server.db import make_engine
from server.main import create_app
from server.services import registry
from server.services.admins import ensure_first_admin
from server.services.datasets import import_dataset
from server.services.training_data import current_training_set
from tests.server.helpers import login
from tests.server.postgres import Cluster, find_bindir, start_cluster

ROOT = Path(__file__).resolve().parents[2]
SECRET = "test-secret-key-0123456789abcdef"
BACKENDS = ["sqlite", "postgresql"]


def alembic_config(settings: Settings) -> Config:
    config = Config(str(ROOT / "alembic.ini"))
    config.set_main_option("script_location", str(ROOT / "migrations"))
    config.attributes["settings"] = settings
    return config


def make_settings(tmp: Path, url: str, blob_dir: Path, **overrides: object) -> Settings:
    values: dict[str, object] = {
        "environment": "test",
        "secret_key": SECRET,
        "first_admin_username": "admin",
        "first_admin_password": "admin-password-for-tests",
        "data_dir": tmp,
        "database_url": url,
        "blob_dir": blob_dir,
    }
    values.update(overrides)
    return Settings(**values)  # type: ignore[arg-type]


@pytest.fixture(scope="session")
def pg_cluster() -> Iterator[Cluster]:
    bindir = find_bindir()
    if bindir is None:
        pytest.skip(
            "PostgreSQL binaries not found (/usr/lib/postgresql/*/bin/initdb); "
            "install the Debian package 'postgresql'"
        )
    cluster = start_cluster(bindir)
    # Stop the cluster also when pytest is ended by SIGTERM (a timeout), not only at the
    # end of the session; SIGKILL leaves it running (its folder is /tmp/robobarista-pg-*).
    atexit.register(cluster.stop)
    if signal.getsignal(signal.SIGTERM) is signal.SIG_DFL:
        signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    try:
        yield cluster
    finally:
        cluster.stop()
        atexit.unregister(cluster.stop)


def _pg_admin(cluster: Cluster, sql: str) -> None:
    engine = sa.create_engine(cluster.url, isolation_level="AUTOCOMMIT")
    try:
        with engine.connect() as connection:
            connection.execute(sa.text(sql))
    finally:
        engine.dispose()


class EmptyDatabases:
    """Fresh empty databases of one backend."""

    def __init__(self, backend: str, tmp: Path, cluster: Cluster | None) -> None:
        self.backend, self.tmp, self.cluster = backend, tmp, cluster

    def new(self, template: str | None = None) -> str:
        name = f"t_{uuid.uuid4().hex[:12]}"
        if self.backend == "sqlite":
            path = self.tmp / f"{name}.sqlite3"
            if template is not None:
                shutil.copyfile(sa.make_url(template).database or "", path)
            return f"sqlite:///{path}"
        assert self.cluster is not None
        source = "" if template is None else f" TEMPLATE {sa.make_url(template).database}"
        _pg_admin(self.cluster, f"CREATE DATABASE {name}{source}")
        return self.cluster.database_url(name)

    def drop(self, url: str) -> None:
        if self.backend == "sqlite":
            Path(sa.make_url(url).database or "").unlink(missing_ok=True)
        else:
            assert self.cluster is not None
            name = sa.make_url(url).database
            _pg_admin(self.cluster, f"DROP DATABASE IF EXISTS {name} WITH (FORCE)")


@pytest.fixture(scope="session", params=BACKENDS)
def backend(request: pytest.FixtureRequest) -> str:
    return str(request.param)


@pytest.fixture(scope="session")
def databases(
    backend: str, request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
) -> EmptyDatabases:
    cluster = request.getfixturevalue("pg_cluster") if backend == "postgresql" else None
    return EmptyDatabases(backend, tmp_path_factory.mktemp(f"db-{backend}"), cluster)


@pytest.fixture(scope="session")
def blob_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One content-addressed store shared by every test (blobs are immutable)."""
    return tmp_path_factory.mktemp("blobs")


@pytest.fixture(scope="session")
def synth_dataset() -> Dataset:
    return generate(SynthConfig(objects=8, seed=1))


@pytest.fixture(scope="session")
def template_url(
    databases: EmptyDatabases,
    synth_dataset: Dataset,
    blob_dir: Path,
    tmp_path_factory: pytest.TempPathFactory,
) -> str:
    """A database at head holding the synthetic dataset, to copy for each test."""
    url = databases.new()
    settings = make_settings(tmp_path_factory.mktemp("template"), url, blob_dir)
    command.upgrade(alembic_config(settings), "head")
    engine = make_engine(url)
    with Session(engine) as db:
        import_dataset(db=db, blobs=BlobStore(blob_dir), dataset=synth_dataset)
        db.commit()
    engine.dispose()
    return url


@pytest.fixture
def db_url(databases: EmptyDatabases, template_url: str) -> Iterator[str]:
    url = databases.new(template=template_url)
    yield url
    databases.drop(url)


@pytest.fixture
def settings(tmp_path: Path, db_url: str, blob_dir: Path) -> Settings:
    return make_settings(tmp_path, db_url, blob_dir)


@pytest.fixture
def engine(settings: Settings) -> Iterator[sa.Engine]:
    engine = make_engine(settings.sqlalchemy_url)
    yield engine
    engine.dispose()


@pytest.fixture
def db(engine: sa.Engine) -> Iterator[Session]:
    with Session(engine, expire_on_commit=False) as session:
        yield session


@pytest.fixture
def blobs(blob_dir: Path) -> BlobStore:
    return BlobStore(blob_dir)


@pytest.fixture
def client(settings: Settings) -> Iterator[TestClient]:
    app = create_app(settings)
    with TestClient(app) as test_client:
        yield test_client
    app.state.engine.dispose()


@pytest.fixture(scope="session")
def empty_template_url(
    databases: EmptyDatabases, blob_dir: Path, tmp_path_factory: pytest.TempPathFactory
) -> str:
    url = databases.new()
    settings = make_settings(tmp_path_factory.mktemp("empty-template"), url, blob_dir)
    command.upgrade(alembic_config(settings), "head")
    return url


@pytest.fixture
def empty_db(databases: EmptyDatabases, empty_template_url: str) -> Iterator[Session]:
    """A session on a database at head holding no data."""
    url = databases.new(template=empty_template_url)
    engine = make_engine(url)
    with Session(engine, expire_on_commit=False) as session:
        yield session
    engine.dispose()
    databases.drop(url)


@pytest.fixture(scope="session")
def fitted_similarity(synth_dataset: Dataset) -> TransferModel:
    """Similarity + weights fitted on the test set (what the template database holds)."""
    model = create("similarity-weights", model_class("similarity-weights").config_class.quick())
    return model.fit(synth_dataset)


@pytest.fixture
def served(
    db: Session, blobs: BlobStore, fitted_similarity: TransferModel
) -> tuple[models.ModelVersion, TransferModel]:
    """Version 1, serving (as a first retrain job leaves it, without the evaluation), and
    its model: similarity + weights fitted on the test set's accepted demonstrations."""
    training = current_training_set(db=db, blobs=blobs, model_name="similarity-weights")
    version = registry.add_candidate(
        db=db,
        blobs=blobs,
        model=fitted_similarity,
        training={**training.record, "model": "similarity-weights"},
        job_id=None,
        parent_id=None,
    )
    return registry.promote(db=db, version_id=version.id), fitted_similarity


@pytest.fixture
def serving(served: tuple[models.ModelVersion, TransferModel]) -> models.ModelVersion:
    return served[0]


@pytest.fixture
def admin_headers(client: TestClient, db: Session, settings: Settings) -> dict[str, str]:
    """The first admin's (an owner's) bearer headers."""
    ensure_first_admin(db=db, settings=settings)
    assert settings.first_admin_password is not None
    return login(client, "admin", settings.first_admin_password.get_secret_value())
