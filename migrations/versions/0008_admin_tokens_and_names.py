"""admins: a token version (sign-out, a new password, disabling revoke every token) and
user names unique regardless of case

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
    with op.batch_alter_table("admins", schema=None) as batch_op:
        batch_op.add_column(
            sa.Column("token_version", sa.Integer(), server_default="0", nullable=False)
        )
    # Two names that differ only in case would make the index fail: say which, with the fix.
    clashes = (
        op.get_bind()
        .execute(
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
    op.create_index("uq_admins_username_lower", "admins", [sa.text("lower(username)")], unique=True)


def downgrade() -> None:
    op.drop_index("uq_admins_username_lower", table_name="admins")
    with op.batch_alter_table("admins", schema=None) as batch_op:
        batch_op.drop_column("token_version")
