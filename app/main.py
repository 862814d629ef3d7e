"""The FastAPI application: REST API under /api/v1, the dashboard at /, plotly at /vendor.

``create_app(settings)`` builds one app; at start-up it migrates the database, starts the
executor and re-queues the runs a previous service left unfinished.
"""

from __future__ import annotations

import logging
from contextlib import asynccontextmanager
from importlib import resources
from pathlib import Path
from typing import Any

from fastapi import APIRouter, Depends, FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.middleware.cors import CORSMiddleware
from fastapi.openapi.utils import get_openapi
from fastapi.responses import FileResponse, HTMLResponse, JSONResponse
from fastapi.staticfiles import StaticFiles

from app import __version__, db
from app.api.deps import get_client
from app.api.routes import health, presets, schemas, simulations
from app.consist_input import ConsistRejected, as_detail
from app.jobs.executor import Executor
from app.jobs.factory import make_executor
from app.jobs.manager import RunManager
from app.schemas import ConsistModel, ResultModel
from app.settings import Settings

log = logging.getLogger("ltdsim.service")

API_PREFIX = "/api/v1"

_PLACEHOLDER = """<!doctype html><html><head><meta charset="utf-8"><title>ltdsim</title></head>
<body><h1>ltdsim</h1><p>The dashboard is not installed here. The REST API is at
<a href="/docs">/docs</a>.</p></body></html>"""


def _web_dir() -> Path | None:
    """The dashboard folder (package ``web``), or None when it is not installed."""
    try:
        folder = resources.files("web")
    except ModuleNotFoundError:
        return None
    # A regular package gives a Path; a namespace package (no __init__.py) a MultiplexedPath.
    candidates = [folder] if isinstance(folder, Path) else getattr(folder, "_paths", [])
    for path in candidates:
        if (Path(path) / "index.html").is_file():
            return Path(path)
    return None


def _plotly_js() -> Path | None:
    try:
        import plotly
    except ImportError:
        return None
    path = Path(plotly.__file__).parent / "package_data" / "plotly.min.js"
    return path if path.is_file() else None


def create_app(settings: Settings | None = None, *, executor: Executor | None = None) -> FastAPI:
    """The service. ``executor`` replaces the one named by the settings (tests use this)."""
    settings = settings or Settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI):  # type: ignore[no-untyped-def]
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
        requeued = manager.start()
        if requeued:
            log.info("%d run(s) resumed after the restart", requeued)
        try:
            yield
        finally:
            manager.stop()
            engine.dispose()

    app = FastAPI(
        title="ltdsim",
        version=__version__,
        summary="Longitudinal dynamic forces in a braking train",
        description="Submit a train consist (MODEL.md §6), follow its run, read the "
        "per-coupler maxima and the stroke/force series. Errors in a consist come back as "
        "422 with every offending field's path, exactly as the engine names them.",
        lifespan=lifespan,
    )
    app.state.settings = settings
    app.state.api_prefix = API_PREFIX

    if settings.cors_origin_list:
        app.add_middleware(
            CORSMiddleware,
            allow_origins=settings.cors_origin_list,
            allow_methods=["*"],
            allow_headers=["*"],
            expose_headers=["Location"],
        )

    @app.exception_handler(ConsistRejected)
    async def _consist_rejected(_request: Request, exc: ConsistRejected) -> JSONResponse:
        return JSONResponse(status_code=422, content={"detail": as_detail(exc.issues)})

    @app.exception_handler(RequestValidationError)
    async def _request_invalid(_request: Request, exc: RequestValidationError) -> JSONResponse:
        # Same shape as a consist problem: loc, path, msg (query and path parameters).
        detail = [
            {
                "loc": list(err["loc"]),
                "path": ".".join(str(p) for p in err["loc"][1:]),
                "msg": err["msg"],
            }
            for err in exc.errors()
        ]
        return JSONResponse(status_code=422, content={"detail": detail})

    api = APIRouter(prefix=API_PREFIX)
    api.include_router(health.router)
    protected = [Depends(get_client)]
    api.include_router(presets.router, dependencies=protected)
    api.include_router(schemas.router, dependencies=protected)
    api.include_router(simulations.router)  # each route takes the client dependency itself
    app.include_router(api)

    plotly_js = _plotly_js()

    @app.get("/vendor/plotly.min.js", include_in_schema=False)
    def _plotly() -> Any:
        if plotly_js is None:
            return JSONResponse(status_code=404, content={"detail": "plotly is not installed"})
        return FileResponse(plotly_js, media_type="text/javascript")

    web_dir = _web_dir()
    if web_dir is not None:
        app.mount("/", StaticFiles(directory=web_dir, html=True), name="web")
    else:

        @app.get("/", include_in_schema=False)
        def _placeholder() -> HTMLResponse:
            return HTMLResponse(_PLACEHOLDER)

    def openapi() -> dict[str, Any]:
        if app.openapi_schema is None:
            schema = get_openapi(
                title=app.title,
                version=app.version,
                summary=app.summary,
                description=app.description,
                routes=app.routes,
            )
            components = schema.setdefault("components", {}).setdefault("schemas", {})
            # The consist body is read raw (the engine validates it), so FastAPI does not
            # see its model; add it for the requestBody's $ref.
            for model in (ConsistModel, ResultModel):
                if model.__name__ not in components:
                    model_schema = model.model_json_schema(
                        ref_template="#/components/schemas/{model}"
                    )
                    for name, definition in model_schema.pop("$defs", {}).items():
                        components.setdefault(name, definition)
                    components[model.__name__] = model_schema
            app.openapi_schema = schema
        return app.openapi_schema

    app.openapi = openapi  # type: ignore[method-assign]
    return app
