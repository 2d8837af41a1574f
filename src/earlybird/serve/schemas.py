"""The web planner's request bodies: pydantic models, so that FastAPI checks
every field (strict types, ranges, no NaN) before a handler runs, and the
OpenAPI page at /docs documents them."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, Field

from earlybird.operations.from_logs import MAX_RADIUS_M
from earlybird.solvers.params import MAX_SEED


class DemIn(BaseModel):
    """An uploaded DEM (GeoJSON input's terrain)."""

    name: str = Field(max_length=255, description="the file's name: .tif/.tiff (GeoTIFF, any "
                                                  "CRS) or an SRTM tile such as N32W098.hgt")
    data: str = Field(max_length=96 * 2**20, description="the raster's bytes, base64")


class ScenarioIn(BaseModel):
    """POST /api/scenarios: a scenario file, or GeoJSON with its settings."""

    scenario: dict[str, Any] = Field(
        description="an earlybird.scenario/1 document, or a GeoJSON FeatureCollection")
    settings: dict[str, Any] | None = Field(
        None, description="GeoJSON input: rounds, weights, energy, profiles, clearance_m (as "
                          "the --settings file of the command line)")
    settings_toml: str | None = Field(
        None, max_length=1_000_000,
        description="GeoJSON input: a settings file's TOML text (the command line's "
                    "--settings file.toml); ``settings`` keys override its keys")
    origin: tuple[float, float] | None = Field(
        None, description="(lon, lat) of the planar origin, for map exports of a scenario "
                          "in metres without one")
    dem: DemIn | None = Field(
        None, description="GeoJSON input: the terrain's DEM (the settings give agl_m, the "
                          "height above the ground flights follow)")


class JobIn(BaseModel):
    """POST /api/jobs: plan a stored scenario (``earlybird plan``)."""

    scenario_id: str
    method: str = Field("ils", strict=True, description="ils (default), gap, opt or tctpa")
    time_limit: float | None = Field(None, strict=True, allow_inf_nan=False,
                                     description="seconds, at most the server's "
                                     "--max-time-limit; none: the solver's default within it")
    seed: int = Field(0, ge=0, le=MAX_SEED, strict=True, description="0..2**63-1")
    reserve: float = Field(0.0, strict=True, allow_inf_nan=False,
                           description="plan each flight to use at most (1 - reserve) of its "
                                       "battery")


class ReplanIn(BaseModel):
    """POST /api/jobs/{id}/replan: the events of the rounds flown (``earlybird replan``)."""

    events: dict[str, Any] = Field(description="an earlybird.events/1 document")
    method: str = Field("ils", strict=True)
    time_limit: float | None = Field(None, strict=True, allow_inf_nan=False)
    seed: int = Field(0, ge=0, le=MAX_SEED, strict=True, description="0..2**63-1")
    reserve: float = Field(0.0, strict=True, allow_inf_nan=False)
    stable: bool = Field(False, strict=True,
                         description="keep next flights unless a change gains enough (the "
                                     "default penalty of replan --stable)")
    scenario: dict[str, Any] | None = Field(
        None, description="the scenario edited (no-fly zones drawn, drones or rounds "
                          "changed; the same targets): replan on it instead")


class LogIn(BaseModel):
    """One uploaded flight log."""

    name: str = Field(description="the file's name: its suffix says the kind (.ulg, .tlog, .bin)")
    drone: str | None = Field(None, description="the drone that flew it (else its MAVLink "
                                               "system id k names the k-th drone)")
    data: str = Field(description="the log's bytes, base64")


class CalibrateIn(BaseModel):
    """POST /api/calibrate: flight logs to an energy profile (``earlybird calibrate``)."""

    logs: list[LogIn] = Field(min_length=1, max_length=64)
    units: Literal["Wh", "J", "kJ"] = Field("Wh", description="units of the linear model and "
                                                              "of the battery (calibrate --units)")
    window_s: float = Field(10.0, gt=0, le=3600, strict=True, allow_inf_nan=False,
                            description="seconds per fitted window")


class SpreadIn(BaseModel):
    """POST /api/wind/spread: a nominal wind and a forecast error."""

    speed_mps: float = Field(ge=0, le=100, strict=False, allow_inf_nan=False,
                             description="the nominal wind's speed (m/s)")
    from_deg: float = Field(ge=0, lt=360, strict=False, allow_inf_nan=False,
                            description="where it blows from, degrees clockwise from north")
    error_mps: float = Field(ge=0, le=50, strict=False, allow_inf_nan=False,
                             description="the forecast's error (generate --wind-error-mps)")


class LogsIn(BaseModel):
    """POST /api/jobs/{id}/events-from-logs: a round's logs to events (``earlybird events``)."""

    round: int = Field(ge=1, strict=True, description="the round the logs are of (after_round)")
    logs: list[LogIn] = Field(min_length=1, max_length=64)
    inspect_radius: float = Field(10.0, gt=0, le=MAX_RADIUS_M, strict=True, allow_inf_nan=False,
                                  description="metres (events --inspect-radius)")
    home_radius: float = Field(25.0, gt=0, le=MAX_RADIUS_M, strict=True, allow_inf_nan=False,
                               description="metres (events --home-radius)")
    wind: bool = Field(False, strict=True, description="add a wind event: the measured wind as the "
                                          "forecast of the rounds left (--wind-from-logs)")
    wind_error_mps: float = Field(0.0, ge=0, le=50, strict=True, allow_inf_nan=False,
                                  description="with wind: eight members "
                                                               "this far off it")
    energy_units: Literal["Wh", "J", "kJ"] | None = Field(
        None, description="the scenario's energy units, for energy_used and battery "
                          "(default: Wh for a rotary-wing model; with a linear model they "
                          "are left out unless given)")
