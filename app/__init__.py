"""ltdsim service: FastAPI routes, pydantic schemas, settings, jobs and storage."""
