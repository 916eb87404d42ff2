"""security: workers bound to a browser, assignment leases, request hashes, rate limits

Revision ID: 0003
Revises: 0002
Create Date: 2026-12-15 04:00:00
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0003"
down_revision: str | None = "0002"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table("workers") as batch_op:
        batch_op.add_column(
            sa.Column("browser", sa.String(length=64), server_default="", nullable=False)
        )
        batch_op.drop_constraint("uq_workers_marketplace_external_id", type_="unique")
        batch_op.create_unique_constraint(
            batch_op.f("uq_workers_marketplace_external_id_browser"),
            ["marketplace", "external_id", "browser"],
        )
    with op.batch_alter_table("assignments") as batch_op:
        batch_op.alter_column("expires_at", new_column_name="reserved_until")
    with op.batch_alter_table("crowd_demonstrations") as batch_op:
        batch_op.add_column(sa.Column("request_hash", sa.String(length=64), nullable=True))
    op.create_table(
        "rate_limits",
        sa.Column("key", sa.String(length=255), nullable=False),
        sa.Column("count", sa.Integer(), nullable=False),
        sa.Column("expires_at", sa.Float(), nullable=False),
        sa.PrimaryKeyConstraint("key", name=op.f("pk_rate_limits")),
    )
    with op.batch_alter_table("rate_limits") as batch_op:
        batch_op.create_index(batch_op.f("ix_rate_limits_expires_at"), ["expires_at"], unique=False)


def downgrade() -> None:
    with op.batch_alter_table("rate_limits") as batch_op:
        batch_op.drop_index(batch_op.f("ix_rate_limits_expires_at"))
    op.drop_table("rate_limits")
    with op.batch_alter_table("crowd_demonstrations") as batch_op:
        batch_op.drop_column("request_hash")
    with op.batch_alter_table("assignments") as batch_op:
        batch_op.alter_column("reserved_until", new_column_name="expires_at")
    with op.batch_alter_table("workers") as batch_op:
        batch_op.drop_constraint("uq_workers_marketplace_external_id_browser", type_="unique")
        batch_op.create_unique_constraint(
            "uq_workers_marketplace_external_id", ["marketplace", "external_id"]
        )
        batch_op.drop_column("browser")
