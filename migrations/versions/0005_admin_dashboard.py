"""the admin dashboard: uploaded scenes (sensor points, plane, supervoxels), picked parts,
manual versions, flagged workers

Revision ID: 0005
Revises: 0004
Create Date: 2026-12-15 04:00:00
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0005"
down_revision: str | None = "0004"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table("scenes") as batch_op:
        batch_op.add_column(sa.Column("source_name", sa.String(length=300), nullable=True))
        batch_op.add_column(sa.Column("source_format", sa.String(length=40), nullable=True))
        batch_op.add_column(
            sa.Column("dropped_points", sa.Integer(), server_default="0", nullable=False)
        )
        batch_op.add_column(sa.Column("organized_shape", sa.JSON(), nullable=True))
        batch_op.add_column(sa.Column("sensor_points_hash", sa.String(length=64), nullable=True))
        batch_op.add_column(sa.Column("world_from_sensor", sa.JSON(), nullable=True))
        batch_op.add_column(sa.Column("plane", sa.JSON(), nullable=True))
        batch_op.add_column(sa.Column("supervoxels_hash", sa.String(length=64), nullable=True))
        batch_op.add_column(sa.Column("supervoxel_edges_hash", sa.String(length=64), nullable=True))
        batch_op.add_column(sa.Column("n_supervoxels", sa.Integer(), nullable=True))
        batch_op.add_column(sa.Column("segmentation_job_id", sa.Integer(), nullable=True))
        batch_op.create_foreign_key(
            batch_op.f("fk_scenes_segmentation_job_id_jobs"),
            "jobs",
            ["segmentation_job_id"],
            ["id"],
        )
    with op.batch_alter_table("parts") as batch_op:
        batch_op.add_column(sa.Column("supervoxels", sa.JSON(), nullable=True))
    with op.batch_alter_table("manuals") as batch_op:
        batch_op.add_column(sa.Column("version", sa.Integer(), server_default="1", nullable=False))
        batch_op.add_column(sa.Column("replaces_id", sa.Integer(), nullable=True))
        batch_op.add_column(
            sa.Column("retired", sa.Boolean(), server_default=sa.false(), nullable=False)
        )
        batch_op.create_foreign_key(
            batch_op.f("fk_manuals_replaces_id_manuals"), "manuals", ["replaces_id"], ["id"]
        )
    with op.batch_alter_table("workers") as batch_op:
        batch_op.add_column(
            sa.Column("flagged", sa.Boolean(), server_default=sa.false(), nullable=False)
        )
        batch_op.add_column(sa.Column("flag_reason", sa.Text(), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("workers") as batch_op:
        batch_op.drop_column("flag_reason")
        batch_op.drop_column("flagged")
    with op.batch_alter_table("manuals") as batch_op:
        batch_op.drop_constraint(batch_op.f("fk_manuals_replaces_id_manuals"), type_="foreignkey")
        batch_op.drop_column("retired")
        batch_op.drop_column("replaces_id")
        batch_op.drop_column("version")
    with op.batch_alter_table("parts") as batch_op:
        batch_op.drop_column("supervoxels")
    with op.batch_alter_table("scenes") as batch_op:
        batch_op.drop_constraint(
            batch_op.f("fk_scenes_segmentation_job_id_jobs"), type_="foreignkey"
        )
        for column in (
            "segmentation_job_id",
            "n_supervoxels",
            "supervoxel_edges_hash",
            "supervoxels_hash",
            "plane",
            "world_from_sensor",
            "sensor_points_hash",
            "organized_shape",
            "dropped_points",
            "source_format",
            "source_name",
        ):
            batch_op.drop_column(column)
