"""``ltdsim serve``: the service under uvicorn with the settings' defaults."""

from __future__ import annotations

import logging

import uvicorn

from app.main import create_app
from app.settings import Settings

log = logging.getLogger("ltdsim.service")


def serve(host: str | None = None, port: int | None = None) -> None:
    """Run the service until interrupted. None: take host/port from the settings."""
    settings = Settings()
    host = host or settings.host
    port = settings.port if port is None else port
    logging.basicConfig(
        level=settings.log_level.upper(), format="%(levelname)s:     %(name)s: %(message)s"
    )
    shown = f"[{host}]" if ":" in host else host
    print(
        f"ltdsim serving on http://{shown}:{port}/  (API docs: http://{shown}:{port}/docs)",
        flush=True,
    )
    if settings.api_key_list:
        log.info("API keys required: %d key(s) from LTDSIM_API_KEYS", len(settings.api_key_list))
    else:
        log.warning("LTDSIM_API_KEYS is unset: the service is open, meant for one local user")
    log.info("database: %s", _redact(settings.effective_database_url))
    log.info(
        "executor: %s, %d worker(s), run time limit %g s",
        settings.executor,
        settings.pool_size,
        settings.run_timeout_s,
    )
    uvicorn.run(create_app(settings), host=host, port=port, log_level=settings.log_level.lower())


def _redact(url: str) -> str:
    from sqlalchemy import make_url

    return make_url(url).render_as_string(hide_password=True)
