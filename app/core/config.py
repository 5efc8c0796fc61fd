"""The service's one settings object, read from ``TTBI_*`` environment variables (or a ``.env`` file).

The API, the worker and Celery are all configured from :class:`Settings`.
Timeouts must be ordered (docs/service.md, "Timeouts"):

    visibility_timeout > task_time_limit > the longest block,
    lease_seconds > store_interval + the longest single speed (a block renews its lease each time it stores).

The validators refuse settings that break that order, and access tokens too short to be secret.
"""

from __future__ import annotations

import os
from functools import lru_cache

from pydantic import Field, SecretStr, field_validator, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

MIN_TOKEN_LENGTH = 16


class Settings(BaseSettings):
    # hide_input_in_errors: an error must never print a token (or a connection string) it was given
    model_config = SettingsConfigDict(env_prefix="TTBI_", env_file=".env", extra="ignore", hide_input_in_errors=True)

    # where things are
    database_url: SecretStr = Field(SecretStr("sqlite:///var/ttbi.sqlite3"),
                                    description="SQLAlchemy URL of the store (SQLite file or PostgreSQL)")
    broker_url: SecretStr = Field(SecretStr("redis://127.0.0.1:6379/0"), description="Celery broker (Redis)")
    queue: str = Field("ttbi", min_length=1, description="Celery queue of the block tasks")
    api_host: str = Field("127.0.0.1", description="Address the API binds to")
    api_port: int = Field(8000, ge=1, le=65535)
    api_threads: int = Field(40, ge=1, description="Threads of the API process that run the routes")
    db_pool_size: int = Field(10, ge=1, description="Database connections kept open per process; the API may "
                                                    "open more, up to TTBI_API_THREADS in all")
    db_pool_timeout: float = Field(10.0, gt=0, description="Seconds a request waits for a database connection "
                                                            "before it gets 503")
    worker_concurrency: int = Field(default_factory=lambda: os.cpu_count() or 1, ge=1,
                                    description="Prefork pool processes per worker")

    # access control
    api_tokens: SecretStr | None = Field(None, description="Comma-separated bearer tokens; unset: the API is open")
    max_active_jobs_per_token: int = Field(8, ge=1, description="Queued or running jobs one token may have")

    allowed_hosts: str = Field("*", description="Comma-separated host names the API answers to (the Host header; "
                                                "*: any). Set it when the API is reachable from browsers: it stops "
                                                "DNS rebinding")

    # limits
    max_body_bytes: int = Field(1_000_000, ge=1_000, description="Largest request body [bytes]")
    max_job_size: float = Field(2e10, gt=0, description="Largest DOF × time steps × speeds of a job")
    max_memory_bytes: float = Field(1e9, gt=0, description="Largest memory one piece of work may need: a case's "
                                                            "static reference, or one speed (solved by a worker, "
                                                            "or a time history by the API) [bytes]")
    block_size: int = Field(8, ge=1, description="Speeds per block (one task)")

    # recovery
    lease_seconds: float = Field(120.0, gt=0, description="A running block without a heartbeat this long is lost")
    store_interval: float = Field(0.5, ge=0, description="A block stores its finished speeds (one transaction, "
                                                         "which renews its lease and checks the job) once this "
                                                         "many seconds have passed since it last stored, and at "
                                                         "its end [s]; 0: after every speed")
    resend_after_seconds: float = Field(300.0, gt=0,
                                        description="A sent block not started this long is sent again (doubling)")
    reaper_interval: float = Field(10.0, gt=0, description="Seconds between two passes of the reaper")
    max_attempts: int = Field(3, ge=1, description="Starts of a block before its job fails")
    task_time_limit: float = Field(1800.0, gt=0, description="Hard time limit of one block [s]")
    visibility_timeout: float = Field(3600.0, gt=0, description="Redis redelivers an unacknowledged task after [s]")
    db_retry_seconds: float = Field(60.0, ge=0, description="A worker's store transaction that fails on its "
                                                             "connection is tried again on a fresh one this long")
    sqlite_busy_timeout_ms: int = Field(30_000, ge=0)

    @field_validator("api_tokens")
    @classmethod
    def _blank_is_open(cls, value: SecretStr | None) -> SecretStr | None:
        return None if value is None or not value.get_secret_value().strip() else value

    @model_validator(mode="after")
    def _tokens_long_enough(self) -> Settings:
        """Checked on the whole settings, whose errors show the tokens masked (a field's error would print them)."""
        short = [t for t in self.tokens if len(t) < MIN_TOKEN_LENGTH]
        if short:
            raise ValueError(f"{len(short)} API token(s) shorter than {MIN_TOKEN_LENGTH} characters")
        return self

    @model_validator(mode="after")
    def _timeouts_ordered(self) -> Settings:
        if not self.visibility_timeout > self.task_time_limit:
            raise ValueError("TTBI_VISIBILITY_TIMEOUT must exceed TTBI_TASK_TIME_LIMIT, or Redis redelivers "
                             "tasks that are still running")
        if not self.lease_seconds > self.store_interval:
            raise ValueError("TTBI_LEASE_SECONDS must exceed TTBI_STORE_INTERVAL (plus the longest speed): a block "
                             "renews its lease only when it stores")
        return self

    @property
    def tokens(self) -> list[str]:
        """The configured bearer tokens ([] when the API is open)."""
        return _split(self.api_tokens.get_secret_value()) if self.api_tokens else []

    @property
    def hosts(self) -> list[str]:
        """The allowed Host names (``["*"]``: any)."""
        return _split(self.allowed_hosts) or ["*"]

    @property
    def soft_time_limit(self) -> float:
        """A block is told to stop (and its job fails with the reason) before the hard limit kills it: 30 s
        earlier, or a quarter of the limit where that is less.  The block notices between two speeds, so the
        gap must hold the longest single speed."""
        return self.task_time_limit - min(30.0, self.task_time_limit / 4)


def _split(text: str) -> list[str]:
    return [t.strip() for t in text.split(",") if t.strip()]


@lru_cache
def get_settings() -> Settings:
    return Settings()
