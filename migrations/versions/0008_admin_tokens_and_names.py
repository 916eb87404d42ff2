"""admins: a token version (sign-out, a new password, disabling revoke every token) and
user names unique regardless of case (``username_key``: the name in lower case)

Revision ID: 0008
Revises: 0007
Create Date: 2026-12-25 09:40:00
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0008"
down_revision: str | None = "0007"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    bind = op.get_bind()
    # Two names that differ only in case cannot both stay: say which, and the fix.
    clashes = (
        bind.execute(
            sa.text(
                "SELECT lower(username) FROM admins GROUP BY lower(username) HAVING count(*) > 1"
            )
        )
        .scalars()
        .all()
    )
    if clashes:
        raise RuntimeError(
            f"admin names that differ only in case: {', '.join(sorted(clashes))}; rename all "
            "but one of each (UPDATE admins SET username = ... WHERE id = ...) and upgrade again"
        )
    with op.batch_alter_table("admins", schema=None) as batch_op:
        batch_op.add_column(
            sa.Column("token_version", sa.Integer(), server_default="0", nullable=False)
        )
        batch_op.add_column(sa.Column("username_key", sa.String(length=100), nullable=True))
    bind.execute(sa.text("UPDATE admins SET username_key = lower(username)"))
    with op.batch_alter_table("admins", schema=None) as batch_op:
        batch_op.alter_column("username_key", existing_type=sa.String(length=100), nullable=False)
        batch_op.create_unique_constraint(batch_op.f("uq_admins_username_key"), ["username_key"])


def downgrade() -> None:
    with op.batch_alter_table("admins", schema=None) as batch_op:
        batch_op.drop_constraint(batch_op.f("uq_admins_username_key"), type_="unique")
        batch_op.drop_column("username_key")
        batch_op.drop_column("token_version")
