"""scene uploads: who uploaded a scene, the bytes it stores, the points it was downsampled
from; object names unique regardless of case

Existing scenes get no uploader (the per-admin quota counts uploads from now on) and 0
stored bytes. The unique ``objects.name_key`` (the name in lower case) fails if two
objects' names differ only in case: rename one (the export would write both into one
folder on a case-insensitive file system) and upgrade again.

Revision ID: 0010
Revises: 0009
Create Date: 2026-12-25 09:40:00
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0010"
down_revision: str | None = "0009"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table("scenes", schema=None) as batch_op:
        batch_op.add_column(sa.Column("uploaded_by", sa.Integer(), nullable=True))
        batch_op.add_column(
            sa.Column("stored_bytes", sa.Integer(), server_default="0", nullable=False)
        )
        batch_op.add_column(sa.Column("downsampled_from", sa.Integer(), nullable=True))
        batch_op.create_foreign_key(
            batch_op.f("fk_scenes_uploaded_by_admins"), "admins", ["uploaded_by"], ["id"]
        )
        batch_op.create_index(batch_op.f("ix_scenes_uploaded_by"), ["uploaded_by"], unique=False)
    with op.batch_alter_table("objects", schema=None) as batch_op:
        batch_op.add_column(sa.Column("name_key", sa.String(length=100), nullable=True))
    op.execute("UPDATE objects SET name_key = lower(name)")
    with op.batch_alter_table("objects", schema=None) as batch_op:
        batch_op.alter_column("name_key", existing_type=sa.String(length=100), nullable=False)
        batch_op.create_unique_constraint(batch_op.f("uq_objects_name_key"), ["name_key"])


def downgrade() -> None:
    with op.batch_alter_table("objects", schema=None) as batch_op:
        batch_op.drop_constraint(batch_op.f("uq_objects_name_key"), type_="unique")
        batch_op.drop_column("name_key")
    with op.batch_alter_table("scenes", schema=None) as batch_op:
        batch_op.drop_index(batch_op.f("ix_scenes_uploaded_by"))
        batch_op.drop_constraint(batch_op.f("fk_scenes_uploaded_by_admins"), type_="foreignkey")
        batch_op.drop_column("downsampled_from")
        batch_op.drop_column("stored_bytes")
        batch_op.drop_column("uploaded_by")
