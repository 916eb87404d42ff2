"""jobs: a claim priority and one-at-a-time kinds (one retrain queued, one running);
studies: the share of a session's tasks that needs a demonstration; sessions: how many
demonstrations they need to complete (fixed when they open; NULL for those before).

The retrain jobs already queued are coalesced: the newest waits, the older ones are
cancelled with the reason (it reads the newest data when it runs, so they would train
on less); of the running ones the newest counts as the one running. Priorities: a
scene's segmentation 0, retraining 2, every other kind 1 (see
``server.services.jobs.JobPriority``).

Revision ID: 0009
Revises: 0008
Create Date: 2026-12-25 09:30:00
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0009"
down_revision: str | None = "0008"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

ONE_AT_A_TIME = sa.text("one_at_a_time AND status IN ('queued', 'running')")


def upgrade() -> None:
    with op.batch_alter_table("jobs") as batch_op:
        batch_op.add_column(sa.Column("priority", sa.Integer(), server_default="1", nullable=False))
        batch_op.add_column(
            sa.Column("one_at_a_time", sa.Boolean(), server_default=sa.false(), nullable=False)
        )
    op.execute("UPDATE jobs SET priority = 0 WHERE kind = 'scene.segment'")
    op.execute("UPDATE jobs SET priority = 2 WHERE kind = 'retrain'")
    op.execute(
        "UPDATE jobs SET status = 'cancelled', finished_at = CURRENT_TIMESTAMP, "
        "error = 'joined the newest queued retrain job (one retrain at a time)' "
        "WHERE kind = 'retrain' AND status = 'queued' AND id < "
        "(SELECT MAX(id) FROM jobs WHERE kind = 'retrain' AND status = 'queued')"
    )
    for status in ("queued", "running"):
        op.execute(
            "UPDATE jobs SET one_at_a_time = true WHERE id = "
            f"(SELECT MAX(id) FROM jobs WHERE kind = 'retrain' AND status = '{status}')"
        )
    with op.batch_alter_table("jobs") as batch_op:
        batch_op.create_index(
            "uq_jobs_one_at_a_time",
            ["kind", "status"],
            unique=True,
            sqlite_where=ONE_AT_A_TIME,
            postgresql_where=ONE_AT_A_TIME,
        )
    op.add_column("studies", sa.Column("min_demonstrated_share", sa.Float(), nullable=True))
    # Sessions opened before keep their terms: no demonstration needed (NULL).
    op.add_column("sessions", sa.Column("min_demonstrations", sa.Integer(), nullable=True))


def downgrade() -> None:
    # Plain ALTER TABLE ... DROP COLUMN (SQLite 3.35+): a batch copy of ``studies`` would
    # drop the table that sessions point at, which SQLite's foreign keys refuse.
    op.drop_column("sessions", "min_demonstrations")
    op.drop_column("studies", "min_demonstrated_share")
    op.drop_index("uq_jobs_one_at_a_time", table_name="jobs")
    op.drop_column("jobs", "one_at_a_time")
    op.drop_column("jobs", "priority")
