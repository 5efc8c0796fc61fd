"""Alembic's command line on the service's database (``TTBI_DATABASE_URL``) and these migrations::

    python -m app.core.migrations current             # the database's revision
    python -m app.core.migrations upgrade head        # what the API and the workers do at start
    python -m app.core.migrations revision --autogenerate -m "what changed"   # after editing app/core/db.py
"""

from __future__ import annotations

import sys
from pathlib import Path

from alembic.config import main

main(argv=["-c", str(Path(__file__).with_name("alembic.ini")), *sys.argv[1:]], prog="python -m app.core.migrations")
