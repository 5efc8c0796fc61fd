"""Baseline: the store's tables as release 0.1 made them (``create_all``).

A database created before the migrations existed has exactly these tables and is only marked as this
revision (:func:`app.core.db.create_schema`); a new database gets them from here.  The types are written
out (``UTCDateTime`` is ``DateTime(timezone=True)`` in the database): a migration never imports the models,
which go on changing after it.

Revision ID: 0001
Revises:
Create Date: 2026-12-15
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0001"
down_revision = None
branch_labels = None
depends_on = None


def _utc(name: str, nullable: bool) -> sa.Column:
    return sa.Column(name, sa.DateTime(timezone=True), nullable=nullable)


def _text(name: str, length: int, nullable: bool = False) -> sa.Column:
    return sa.Column(name, sa.String(length=length), nullable=nullable)


def _number(name: str, kind=sa.Integer) -> sa.Column:
    return sa.Column(name, kind(), nullable=False)


def upgrade() -> None:
    op.create_table("cases", _text("id", 32), _text("owner", 64, True), _text("name", 200),
                    sa.Column("document", sa.JSON(), nullable=False), _utc("created_at", False),
                    sa.PrimaryKeyConstraint("id"))
    op.create_index("ix_cases_owner", "cases", ["owner"])
    op.create_table("locks", _text("name", 64), _text("holder", 200), _utc("expires_at", False),
                    sa.PrimaryKeyConstraint("name"))
    op.create_table("studies", _text("id", 32), _text("owner", 64, True), _text("owner_key", 64), _text("name", 200),
                    sa.Column("document", sa.JSON(), nullable=False), _text("idempotency_key", 200, True),
                    _text("request_hash", 64, True), _utc("created_at", False),
                    sa.PrimaryKeyConstraint("id"), sa.UniqueConstraint("owner_key", "idempotency_key"))
    op.create_index("ix_studies_created_at", "studies", ["created_at"])
    op.create_index("ix_studies_owner_created", "studies", ["owner", "created_at"])
    op.create_table("jobs", _text("id", 32), _text("case_id", 32), _text("owner", 64, True), _text("owner_key", 64),
                    _text("status", 16), sa.Column("speeds", sa.JSON(), nullable=False), _number("total"),
                    sa.Column("summary", sa.JSON(), nullable=False), _number("size", sa.Float),
                    sa.Column("error", sa.Text(), nullable=True), _text("idempotency_key", 200, True),
                    _text("request_hash", 64, True), _utc("created_at", False), _utc("started_at", True),
                    _utc("finished_at", True),
                    sa.ForeignKeyConstraint(["case_id"], ["cases.id"]), sa.PrimaryKeyConstraint("id"),
                    sa.UniqueConstraint("owner_key", "idempotency_key"))
    op.create_index("ix_jobs_created_at", "jobs", ["created_at"])
    op.create_index("ix_jobs_owner_created", "jobs", ["owner", "created_at"])
    op.create_index("ix_jobs_status", "jobs", ["status"])
    op.create_table("blocks", sa.Column("id", sa.Integer(), autoincrement=True, nullable=False), _text("job_id", 32),
                    _number("index"), _number("lo"), _number("hi"), _text("state", 16), _text("task_id", 64, True),
                    _text("owner", 200, True), _utc("leased_at", True), _utc("heartbeat_at", True),
                    _number("attempts"), _utc("sent_at", True), _number("sends"),
                    sa.Column("error", sa.Text(), nullable=True),
                    sa.ForeignKeyConstraint(["job_id"], ["jobs.id"]), sa.PrimaryKeyConstraint("id"),
                    sa.UniqueConstraint("job_id", "index"))
    op.create_index("ix_blocks_job_id", "blocks", ["job_id"])
    op.create_index("ix_blocks_state", "blocks", ["state"])
    op.create_table("speed_results", _text("job_id", 32), _number("speed_index"), _number("speed", sa.Float),
                    sa.Column("result", sa.JSON(), nullable=False), _utc("stored_at", False),
                    sa.ForeignKeyConstraint(["job_id"], ["jobs.id"]), sa.PrimaryKeyConstraint("job_id", "speed_index"))
    op.create_table("study_jobs", _text("study_id", 32), _number("index"), _text("label", 100), _text("job_id", 32),
                    sa.ForeignKeyConstraint(["job_id"], ["jobs.id"]),
                    sa.ForeignKeyConstraint(["study_id"], ["studies.id"]), sa.PrimaryKeyConstraint("study_id", "index"))
    op.create_index("ix_study_jobs_job_id", "study_jobs", ["job_id"])


def downgrade() -> None:
    for table in ("study_jobs", "speed_results", "blocks", "jobs", "studies", "locks", "cases"):
        op.drop_table(table)  # its indexes go with it
