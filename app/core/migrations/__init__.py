"""The store's schema migrations (Alembic): one revision per change of the tables in :mod:`app.core.db`.

``versions/0001_baseline.py`` is the schema of release 0.1 (the tables ``create_all`` made, unchanged
since they were written); every later change of a table is a new revision on top of it.  The API and
each worker bring their database to the newest revision at start (:func:`app.core.db.create_schema`).
"""
