"""worker checks: the checks made on a submission, and skip / problem reports

Revision ID: 0006
Revises: 0005
Create Date: 2026-12-16 06:00:00
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0006"
down_revision: str | None = "0005"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table("crowd_demonstrations") as batch_op:
        batch_op.add_column(sa.Column("checks", sa.JSON(), nullable=True))
    op.create_table(
        "task_reports",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("assignment_id", sa.Integer(), nullable=False),
        sa.Column("worker_id", sa.Integer(), nullable=False),
        sa.Column("step_id", sa.Integer(), nullable=False),
        sa.Column("kind", sa.String(length=20), nullable=False),
        sa.Column("reason", sa.String(length=40), nullable=False),
        sa.Column("comment", sa.Text(), nullable=True),
        sa.Column(
            "created_at", sa.DateTime(timezone=True), server_default=sa.func.now(), nullable=False
        ),
        sa.ForeignKeyConstraint(
            ["assignment_id"],
            ["assignments.id"],
            name=op.f("fk_task_reports_assignment_id_assignments"),
            ondelete="CASCADE",
        ),
        sa.ForeignKeyConstraint(
            ["step_id"], ["manual_steps.id"], name=op.f("fk_task_reports_step_id_manual_steps")
        ),
        sa.ForeignKeyConstraint(
            ["worker_id"], ["workers.id"], name=op.f("fk_task_reports_worker_id_workers")
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_task_reports")),
    )
    with op.batch_alter_table("task_reports") as batch_op:
        for column in ("assignment_id", "step_id", "worker_id"):
            batch_op.create_index(batch_op.f(f"ix_task_reports_{column}"), [column], unique=False)


def downgrade() -> None:
    with op.batch_alter_table("task_reports") as batch_op:
        for column in ("worker_id", "step_id", "assignment_id"):
            batch_op.drop_index(batch_op.f(f"ix_task_reports_{column}"))
    op.drop_table("task_reports")
    with op.batch_alter_table("crowd_demonstrations") as batch_op:
        batch_op.drop_column("checks")
