"""Alembic's environment for the store: the target is the tables of :mod:`app.core.db`.

Migrations run inside the transaction that holds the migration lock
(:func:`app.core.db.migration_transaction`): the service's (:func:`app.core.db.create_schema` passes it as
``config.attributes["connection"]``), or one of their own from ``python -m app.core.migrations`` (alembic's
command line) on ``TTBI_DATABASE_URL``.
"""

from __future__ import annotations

from alembic import context

from app.core.config import get_settings
from app.core.db import Base, UTCDateTime, migration_transaction


def render_item(kind: str, obj, _context) -> str | bool:
    """A new revision spells the store's ``UTCDateTime`` as the type the database has (migrations never
    import the models)."""
    return "sa.DateTime(timezone=True)" if kind == "type" and isinstance(obj, UTCDateTime) else False


def run_migrations(connection) -> None:
    context.configure(connection=connection, target_metadata=Base.metadata, compare_type=True,
                      render_item=render_item)
    with context.begin_transaction():
        context.run_migrations()


connection = context.config.attributes.get("connection")
if connection is not None:
    run_migrations(connection)
else:
    with migration_transaction(get_settings()) as locked:
        run_migrations(locked)
