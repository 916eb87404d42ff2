"""the learning loop: job leases and progress, the model registry, robots' API keys

Revision ID: 0004
Revises: 0003
Create Date: 2026-12-15 03:00:00
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0004"
down_revision: str | None = "0003"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

SERVING = sa.text("status = 'serving'")


def upgrade() -> None:
    with op.batch_alter_table("jobs") as batch_op:
        batch_op.add_column(sa.Column("lease_until", sa.DateTime(timezone=True), nullable=True))
        batch_op.add_column(sa.Column("heartbeat_at", sa.DateTime(timezone=True), nullable=True))
        batch_op.add_column(sa.Column("claim_token", sa.String(length=32), nullable=True))
        batch_op.add_column(sa.Column("attempts", sa.Integer(), server_default="0", nullable=False))
        batch_op.add_column(
            sa.Column("max_attempts", sa.Integer(), server_default="3", nullable=False)
        )
        batch_op.add_column(
            sa.Column("cancel_requested", sa.Boolean(), server_default=sa.false(), nullable=False)
        )
        batch_op.add_column(sa.Column("progress", sa.JSON(), server_default="{}", nullable=False))
        batch_op.add_column(sa.Column("dedupe_key", sa.String(length=100), nullable=True))
        batch_op.create_unique_constraint(batch_op.f("uq_jobs_dedupe_key"), ["dedupe_key"])
    with op.batch_alter_table("model_versions") as batch_op:
        batch_op.add_column(sa.Column("parent_id", sa.Integer(), nullable=True))
        batch_op.add_column(sa.Column("previous_id", sa.Integer(), nullable=True))
        batch_op.add_column(sa.Column("training", sa.JSON(), server_default="{}", nullable=False))
        batch_op.add_column(sa.Column("evaluation", sa.JSON(), nullable=True))
        batch_op.add_column(
            sa.Column("decision", sa.String(length=20), server_default="pending", nullable=False)
        )
        batch_op.add_column(sa.Column("decision_reason", sa.Text(), nullable=True))
        batch_op.add_column(sa.Column("report", sa.JSON(), nullable=True))
        batch_op.add_column(sa.Column("promoted_at", sa.DateTime(timezone=True), nullable=True))
        batch_op.add_column(sa.Column("retired_at", sa.DateTime(timezone=True), nullable=True))
        batch_op.create_foreign_key(
            batch_op.f("fk_model_versions_parent_id_model_versions"),
            "model_versions",
            ["parent_id"],
            ["id"],
        )
        batch_op.create_foreign_key(
            batch_op.f("fk_model_versions_previous_id_model_versions"),
            "model_versions",
            ["previous_id"],
            ["id"],
        )
        batch_op.create_index(batch_op.f("ix_model_versions_job_id"), ["job_id"], unique=False)
        batch_op.create_index(
            "uq_model_versions_one_serving",
            ["status"],
            unique=True,
            sqlite_where=SERVING,
            postgresql_where=SERVING,
        )
    op.create_table(
        "api_keys",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("name", sa.String(length=100), nullable=False),
        sa.Column("prefix", sa.String(length=16), nullable=False),
        sa.Column("key_hash", sa.String(length=64), nullable=False),
        sa.Column(
            "created_at", sa.DateTime(timezone=True), server_default=sa.func.now(), nullable=False
        ),
        sa.Column("created_by", sa.Integer(), nullable=True),
        sa.Column("revoked_at", sa.DateTime(timezone=True), nullable=True),
        sa.ForeignKeyConstraint(
            ["created_by"], ["admins.id"], name=op.f("fk_api_keys_created_by_admins")
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_api_keys")),
        sa.UniqueConstraint("key_hash", name=op.f("uq_api_keys_key_hash")),
    )


def downgrade() -> None:
    op.drop_table("api_keys")
    with op.batch_alter_table("model_versions") as batch_op:
        batch_op.drop_index("uq_model_versions_one_serving")
        batch_op.drop_index(batch_op.f("ix_model_versions_job_id"))
        batch_op.drop_constraint(
            batch_op.f("fk_model_versions_previous_id_model_versions"), type_="foreignkey"
        )
        batch_op.drop_constraint(
            batch_op.f("fk_model_versions_parent_id_model_versions"), type_="foreignkey"
        )
        for column in (
            "retired_at",
            "promoted_at",
            "report",
            "decision_reason",
            "decision",
            "evaluation",
            "training",
            "previous_id",
            "parent_id",
        ):
            batch_op.drop_column(column)
    with op.batch_alter_table("jobs") as batch_op:
        batch_op.drop_constraint(batch_op.f("uq_jobs_dedupe_key"), type_="unique")
        for column in (
            "dedupe_key",
            "progress",
            "cancel_requested",
            "max_attempts",
            "attempts",
            "claim_token",
            "heartbeat_at",
            "lease_until",
        ):
            batch_op.drop_column(column)
