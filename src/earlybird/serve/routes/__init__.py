"""The web planner's API as FastAPI routers, one module per resource."""

from __future__ import annotations

from fastapi import APIRouter

from earlybird.serve.routes import jobs, results, scenarios

router = APIRouter()
router.include_router(scenarios.router)
router.include_router(jobs.router)
router.include_router(results.router)
