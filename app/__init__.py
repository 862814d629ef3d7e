"""ltdsim service: FastAPI routes, pydantic schemas, settings, jobs and storage."""

from importlib import metadata

try:
    __version__ = metadata.version("ltdsim")
except metadata.PackageNotFoundError:  # a source tree that was never installed
    __version__ = "0.0.0+source"
