"""The app assembly: the FastAPI application of the REST API under /api/v1, each resource's
router included here, beside the pages (app.platform.pages).

``create_app(settings)`` builds one app; at start-up it migrates the database, starts the
executor and re-queues the runs a previous service left unfinished. Its OpenAPI
(``/openapi.json``) says what this instance does (app.platform.openapi): security only with
API keys, every error with its body.
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import Any

from fastapi import APIRouter, Depends, FastAPI
from fastapi.middleware.cors import CORSMiddleware
from fastapi.routing import APIRoute
from sqlalchemy.exc import SQLAlchemyError

from app import __version__
from app.consist_schema import routes as consist_schema
from app.exports import routes as exports
from app.health import routes as health
from app.platform import db
from app.platform.deps import get_client
from app.platform.error_handlers import add_error_handlers
from app.platform.jobs.executor import Executor
from app.platform.jobs.factory import make_executor
from app.platform.jobs.manager import RunManager
from app.platform.openapi import openapi_schema
from app.platform.pages import mount_pages
from app.platform.security import SecuredFastAPI
from app.platform.settings import Settings
from app.presets import routes as presets
from app.previews import routes as previews
from app.previews.service import BrakeEffortRequest
from app.reports import routes as reports
from app.simulations import routes as simulations
from app.simulations.result_schema import ResultModel
from app.studies import routes as studies
from app.studies.manager import StudyManager
from app.studies.schemas import study_schemas
from app.trains import routes as trains
from app.trains.templates import seed_builtin_templates
from engine.schema import ConsistModel

log = logging.getLogger("ltdsim.service")

API_PREFIX = "/api/v1"


def _operation_id(route: APIRoute) -> str:
    return route.name


def create_app(settings: Settings | None = None, *, executor: Executor | None = None) -> FastAPI:
    """The service. ``executor`` replaces the one named by the settings (tests use this)."""
    settings = settings or Settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        engine = db.make_engine(settings.effective_database_url)
        db.upgrade(engine)
        manager = RunManager(
            db.make_sessionmaker(engine),
            executor or make_executor(settings),
            instance_id=settings.instance_id,
            lease_timeout_s=settings.lease_timeout_s,
        )
        app.state.db_engine = engine
        app.state.sessions = manager.sessions
        app.state.manager = manager
        try:
            with manager.sessions() as session:
                seeded = seed_builtin_templates(session, settings=settings)
        except SQLAlchemyError as exc:
            # the templates are a convenience: a database busy or restarting at this moment
            # must not stop the service from starting; the next start stores them
            log.warning("built-in vehicle templates not stored this start: %s", exc)
            seeded = []
        if seeded:
            log.info("built-in vehicle templates stored: %s", ", ".join(seeded))
        requeued = manager.start()
        if requeued:
            log.info("%d run(s) resumed after the restart", requeued)
        # after the run manager's start: its first heartbeat has renewed this instance's
        # lease, under which the studies are owned too (app.studies.manager)
        study_manager = StudyManager(
            manager.sessions,
            manager.executor,
            instance_id=settings.instance_id,
            lease_timeout_s=settings.lease_timeout_s,
            chunk_runs=settings.study_chunk_runs,
        )
        app.state.study_manager = study_manager
        study_manager.start()
        try:
            yield
        finally:
            # before the executor stops: no chunk is submitted to a stopped executor
            await asyncio.to_thread(study_manager.stop)
            # Off the event loop: a drain (app.state.drain_s, set by app.server on SIGTERM)
            # takes seconds, and the signal handler must still see a second signal.
            await asyncio.to_thread(manager.stop, drain_s=app.state.drain_s)
            engine.dispose()

    app = SecuredFastAPI(
        title="ltdsim",
        version=__version__,
        summary="Longitudinal dynamic forces in a braking train",
        description="Submit a train consist (docs/model.md §6), follow its run, read the "
        "per-coupler maxima and the stroke/force series. Errors in a consist come back as "
        "422 with every offending field's path, exactly as the engine names them.",
        lifespan=lifespan,
        # Served below from the app's own files, not FastAPI's CDN.
        docs_url=None,
        redoc_url=None,
        # operationId = the route function's name (create_simulation, list_studies, ...):
        # what a generated client calls its methods; tests/unit/app/test_operation_ids.py
        # holds them, so that a rename is a deliberate change of the contract
        generate_unique_id_function=_operation_id,
    )
    app.state.settings = settings
    app.state.api_prefix = API_PREFIX
    app.state.drain_s = 0.0  # how long the running runs get at shutdown (app.server)

    if settings.cors_origin_list:
        app.add_middleware(
            CORSMiddleware,
            allow_origins=settings.cors_origin_list,
            allow_methods=["*"],
            allow_headers=["*"],
            expose_headers=["Location"],
        )

    add_error_handlers(app)

    api = APIRouter(prefix=API_PREFIX)
    api.include_router(health.router)
    protected = [Depends(get_client)]
    api.include_router(presets.router, dependencies=protected)
    api.include_router(consist_schema.router, dependencies=protected)
    api.include_router(trains.router, dependencies=protected)
    api.include_router(simulations.router)  # each route takes the client dependency itself
    api.include_router(studies.router)  # as simulations
    api.include_router(exports.router)
    api.include_router(reports.router)
    api.include_router(previews.router)
    app.include_router(api)

    mount_pages(app)

    def openapi() -> dict[str, Any]:
        if app.openapi_schema is None:
            app.openapi_schema = openapi_schema(
                app,
                settings,
                models=(ConsistModel, ResultModel, BrakeEffortRequest),
                components=study_schemas(),
            )
        return app.openapi_schema

    app.openapi = openapi  # type: ignore[method-assign]
    return app
