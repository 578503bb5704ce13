"""One Settings object, read from PLATOON_* environment variables."""

from __future__ import annotations

import os
from pathlib import Path

from pydantic import Field, field_validator
from pydantic_settings import BaseSettings, SettingsConfigDict


class Settings(BaseSettings):
    """Everything the service can be told, with embedded defaults (SQLite, local workers, open access)."""

    model_config = SettingsConfigDict(env_prefix="PLATOON_")

    data_dir: Path = Field(Path("platoon-data"), description="run folders and the default SQLite file")
    database_url: str | None = Field(None, description="any SQLAlchemy URL; default: SQLite in data_dir")
    workers: int = Field(default_factory=lambda: os.cpu_count() or 1, ge=1, le=64)
    api_key: str | None = Field(None, description="required in X-API-Key when set; printable ASCII")
    max_request_bytes: int = Field(1_000_000, gt=0)
    max_network_bytes: int = Field(20_000_000, gt=0, description="largest uploaded network (.net.xml and routes)")
    max_agents: int = Field(2_000, gt=0)
    max_steps: int = Field(2_000_000, gt=0, description="duration / step of one run")
    max_samples: int = Field(5_000_000, gt=0, description="recorded (time, agent) samples of one run")
    max_values: int = Field(
        50_000, gt=0, description="JSON values in one scenario and its overrides, checked before validation"
    )
    max_events: int = Field(
        100_000, gt=0, description="changes of the communication graph of one run (expected random link failures)"
    )
    max_queued_per_key: int = Field(200, gt=0)
    max_batch_tasks: int = Field(1_000, gt=0, description="tasks (points x seeds) one batch may plan")
    shutdown_grace_s: float = Field(
        30.0, ge=0, le=3600, allow_inf_nan=False, description="how long a stop waits for running runs to finish"
    )

    @field_validator("api_key")
    @classmethod
    def _header_text(cls, v: str | None) -> str | None:
        if v is not None and not (v and all("!" <= ch <= "~" for ch in v)):
            raise ValueError("must be printable ASCII without spaces: it travels in an HTTP header")
        return v

    @property
    def networks_dir(self) -> Path:
        """Where uploaded networks are kept, one folder per id (a registered networks folder)."""
        return self.data_dir / "networks"

    @property
    def url(self) -> str:
        return self.database_url or f"sqlite:///{(self.data_dir / 'platoon.sqlite').resolve()}"
