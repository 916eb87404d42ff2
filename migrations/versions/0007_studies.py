"""studies: their tasks and targets, session size, tutorial, entry links; sessions point
at their study

Every study name that sessions already carry (``sessions.study``: an invite's study, an
MTurk hitId, a Prolific STUDY_ID) becomes a study row without tasks (it serves every
task, as before), and those sessions point at it: no session loses its study.

Revision ID: 0007
Revises: 0006
Create Date: 2026-12-15 06:30:00
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0007"
down_revision: str | None = "0006"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.create_table(
        "studies",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("name", sa.String(length=200), nullable=False),
        sa.Column("title", sa.String(length=200), server_default="", nullable=False),
        sa.Column("status", sa.String(length=20), server_default="active", nullable=False),
        sa.Column("session_size", sa.Integer(), nullable=True),
        sa.Column("target_per_task", sa.Integer(), nullable=True),
        sa.Column("tutorial_step_id", sa.Integer(), nullable=True),
        sa.Column("completion_code", sa.String(length=64), nullable=True),
        sa.Column("created_by", sa.Integer(), nullable=True),
        sa.Column(
            "created_at", sa.DateTime(timezone=True), server_default=sa.func.now(), nullable=False
        ),
        sa.ForeignKeyConstraint(
            ["created_by"], ["admins.id"], name=op.f("fk_studies_created_by_admins")
        ),
        sa.ForeignKeyConstraint(
            ["tutorial_step_id"],
            ["manual_steps.id"],
            name=op.f("fk_studies_tutorial_step_id_manual_steps"),
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_studies")),
        sa.UniqueConstraint("name", name=op.f("uq_studies_name")),
    )
    op.create_table(
        "study_tasks",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("study_id", sa.Integer(), nullable=False),
        sa.Column("step_id", sa.Integer(), nullable=False),
        sa.Column("position", sa.Integer(), nullable=False),
        sa.Column("target", sa.Integer(), nullable=True),
        sa.ForeignKeyConstraint(
            ["step_id"], ["manual_steps.id"], name=op.f("fk_study_tasks_step_id_manual_steps")
        ),
        sa.ForeignKeyConstraint(
            ["study_id"],
            ["studies.id"],
            name=op.f("fk_study_tasks_study_id_studies"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_study_tasks")),
        sa.UniqueConstraint("study_id", "step_id", name=op.f("uq_study_tasks_study_id_step_id")),
    )
    with op.batch_alter_table("study_tasks") as batch_op:
        batch_op.create_index(batch_op.f("ix_study_tasks_step_id"), ["step_id"], unique=False)
    op.create_table(
        "study_links",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("study_id", sa.Integer(), nullable=False),
        sa.Column("kind", sa.String(length=20), nullable=False),
        sa.Column("label", sa.String(length=200), server_default="", nullable=False),
        sa.Column("token", sa.String(length=64), nullable=False),
        sa.Column("code", sa.Text(), nullable=True),
        sa.Column("code_hash", sa.String(length=64), nullable=True),
        sa.Column("expires_at", sa.DateTime(timezone=True), nullable=True),
        sa.Column("revoked_at", sa.DateTime(timezone=True), nullable=True),
        sa.Column("created_by", sa.Integer(), nullable=True),
        sa.Column(
            "created_at", sa.DateTime(timezone=True), server_default=sa.func.now(), nullable=False
        ),
        sa.ForeignKeyConstraint(
            ["created_by"], ["admins.id"], name=op.f("fk_study_links_created_by_admins")
        ),
        sa.ForeignKeyConstraint(
            ["study_id"],
            ["studies.id"],
            name=op.f("fk_study_links_study_id_studies"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_study_links")),
        sa.UniqueConstraint("code_hash", name=op.f("uq_study_links_code_hash")),
        sa.UniqueConstraint("token", name=op.f("uq_study_links_token")),
    )
    with op.batch_alter_table("study_links") as batch_op:
        batch_op.create_index(batch_op.f("ix_study_links_study_id"), ["study_id"], unique=False)
    with op.batch_alter_table("sessions") as batch_op:
        batch_op.add_column(sa.Column("study_id", sa.Integer(), nullable=True))
        batch_op.add_column(sa.Column("link_id", sa.Integer(), nullable=True))
        batch_op.create_index(batch_op.f("ix_sessions_study_id"), ["study_id"], unique=False)
        batch_op.create_foreign_key(
            batch_op.f("fk_sessions_study_id_studies"), "studies", ["study_id"], ["id"]
        )
        batch_op.create_foreign_key(
            batch_op.f("fk_sessions_link_id_study_links"), "study_links", ["link_id"], ["id"]
        )
    # The studies sessions named so far become rows, and those sessions point at them.
    op.execute(
        "INSERT INTO studies (name, title, status) "
        "SELECT DISTINCT study, '', 'active' FROM sessions WHERE study IS NOT NULL"
    )
    op.execute(
        "UPDATE sessions SET study_id = "
        "(SELECT studies.id FROM studies WHERE studies.name = sessions.study) "
        "WHERE study IS NOT NULL"
    )


def downgrade() -> None:
    # ``sessions.study`` still holds every session's study name: nothing is lost.
    with op.batch_alter_table("sessions") as batch_op:
        batch_op.drop_constraint(batch_op.f("fk_sessions_link_id_study_links"), type_="foreignkey")
        batch_op.drop_constraint(batch_op.f("fk_sessions_study_id_studies"), type_="foreignkey")
        batch_op.drop_index(batch_op.f("ix_sessions_study_id"))
        batch_op.drop_column("link_id")
        batch_op.drop_column("study_id")
    with op.batch_alter_table("study_links") as batch_op:
        batch_op.drop_index(batch_op.f("ix_study_links_study_id"))
    op.drop_table("study_links")
    with op.batch_alter_table("study_tasks") as batch_op:
        batch_op.drop_index(batch_op.f("ix_study_tasks_step_id"))
    op.drop_table("study_tasks")
    op.drop_table("studies")
