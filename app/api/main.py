"""All routers of the API."""

from fastapi import APIRouter

from app.api.routes import cases, compare, examples, history, jobs, results, schemas, studies, trains, utils
from app.dashboard import routes as dashboard

api_router = APIRouter()
api_router.include_router(utils.router)
api_router.include_router(cases.router)
api_router.include_router(jobs.router)
api_router.include_router(results.router)
api_router.include_router(history.router)
api_router.include_router(examples.router)
api_router.include_router(compare.router)
api_router.include_router(studies.router)
api_router.include_router(schemas.router)
api_router.include_router(trains.router)
api_router.include_router(dashboard.router)
