"""Energy models fitted from flight logs (``earlybird calibrate``).

A log (:mod:`earlybird.io.flightlogs`) is cut into its flights (the spans in
the air, at least :data:`MIN_FLIGHT_S` long) and each flight into windows of
``window_s`` seconds. In each window the battery energy used (the logged
counter, or the integral of V * I) is what both models must explain:

- **linear** (the paper's, Sec. V-A): E = a * (seconds slower than
  :data:`HOVER_BELOW_MPS`) + b * (metres flown faster), by non-negative
  least squares over the windows: ``hover_cost`` a and ``distance_cost`` b;
- **rotary-wing** (Zeng, Xu and Zhang 2019, Eq. (12), as
  :class:`~earlybird.model.energy.RotaryWingEnergy`): battery power
  P(V) / efficiency = c1 (1 + 3 V^2 / U^2) + c2 induced(V) + c3 V^3 at the
  airspeed V = |ground velocity - wind| (the logged wind estimate, else
  still air), with the tip speed U and the hover induced velocity v0 from the
  airframe's mass, rotor and air (the preset unless given). The window
  energies are linear in (c1, c2, c3), fitted by non-negative least squares
  and mapped back to the model's ``profile_drag``, ``induced_correction``
  and ``fuselage_drag_ratio``.

Climbing (terrain, formats.md): each window's metres climbed and descended,
from the logged height with a deadband of :data:`CLIMB_DEADBAND_M` (jitter
is no climb). With enough of them (:data:`MIN_CLIMB_M` in all, in at least
three windows) the linear model gains ``climb_cost`` and ``descent_cost``
(two more columns of the same least squares) and the rotary-wing model its
climb term, m g / efficiency per metre climbed, fitted as a fourth column
and reported as its ``climb_efficiency``; with too little, both are left
out and the notes say so.

Quality: R^2 and the RMS residual over the windows, and each flight's energy
predicted by a fit that left it out, against what it used (percent error);
with a single flight, its two halves stand in for flights.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from earlybird.errors import InputError
from earlybird.io.flightlogs import FlightLog, distinct_logs
from earlybird.model.energy import RotaryWingEnergy

MIN_FLIGHT_S = 30.0
"""A span in the air shorter than this is not a flight (a hop, a glitch)."""
HOVER_BELOW_MPS = 1.0
"""Ground speeds below this count as hovering for the linear model."""
UNITS = {"Wh": 1.0, "J": 3600.0, "kJ": 3.6}
MIN_CLIMB_M = 50.0
"""The metres climbed the logs must hold (in at least three windows of
:data:`MIN_WINDOW_CLIMB_M`) for the climb terms to be fitted."""
MIN_WINDOW_CLIMB_M = 5.0
CLIMB_DEADBAND_M = 0.5
"""A change of height smaller than this, from the last turn, is not counted."""
MAX_WINDOWS = 100_000
"""Most windows a calibration cuts its logs into (the work and memory grow with them)."""
"""Energy units the linear profile can be written in (per Wh)."""


@dataclass
class Window:
    """A stretch of one logged flight: its span, the energy used and the hover
    and flight it held, one row of the calibration's regression.
    """

    flight: int
    start_s: float
    end_s: float
    used_wh: float
    hover_s: float
    metres: float
    features: NDArray[np.float64]
    """The rotary-wing model's three features integrated over the window (Wh units)."""
    climbed: float = 0.0
    """Metres climbed in the window (the logged height, deadband: module docstring)."""
    descended: float = 0.0


@dataclass
class Calibration:
    """What :func:`calibrate` fitted, and how well."""

    linear: dict[str, float]
    """``hover_cost`` (Wh/s) and ``distance_cost`` (Wh/m); with climbing in the
    logs ``climb_cost`` and ``descent_cost`` (Wh per metre)."""
    rotary_wing: dict[str, Any] | None
    fit: dict[str, dict[str, float]]
    validation: list[dict[str, Any]]
    flights: list[dict[str, Any]]
    windows: list[Window] = field(repr=False, default_factory=list)
    notes: list[str] = field(default_factory=list)
    distance_basis: str = "air"
    """What ``distance_cost`` is per: ``"air"`` (metres through the air, the
    logs' wind estimate taken off the ground velocity: what the linear model
    in wind prices, formats.md) or ``"ground"`` (the logs have no wind)."""

    def to_dict(self, units: str = "Wh") -> dict[str, Any]:
        scale = UNITS[units]
        return {
            "format": "earlybird.energy-profile/1",
            "units": units,
            "linear": {"model": "linear",
                       **{key: value * scale for key, value in self.linear.items()}},
            "distance_per": f"{self.distance_basis}_metre",
            "rotary_wing": self.rotary_wing,
            "fit": self.fit,
            "validation": self.validation,
            "flights": self.flights,
            "notes": self.notes,
        }


def calibrate(logs: list[FlightLog], *, window_s: float = 10.0,
              airframe: RotaryWingEnergy | None = None) -> Calibration:
    """Fit both energy models to ``logs`` (module docstring).

    Raises
    ------
    InputError
        When the logs hold no flight, or too little variety to fit (no
        forward flight, no hover), in one line saying what is missing.
    """
    if not (isinstance(window_s, (int, float)) and math.isfinite(window_s) and window_s > 0):
        raise InputError(f"window_s: must be a number > 0 s, got {window_s}")
    spacing = max((float(np.median(np.diff(log.t))) for log in logs if len(log.t) > 1),
                  default=0.0)
    if window_s < 2 * spacing:  # a window must hold samples to difference
        raise InputError(f"window_s: {window_s:g} s is shorter than two of the logs' samples "
                         f"({spacing:.3g} s apart): at least {2 * spacing:.3g} s")
    airborne = sum(float(log.t[-1] - log.t[0]) for log in logs if len(log.t) > 1)
    if airborne / window_s > MAX_WINDOWS:
        raise InputError(f"window_s: {window_s:g} s cuts {airborne:.0f} s of logs into more "
                         f"than {MAX_WINDOWS:,} windows: at least {airborne / MAX_WINDOWS:.3g} s")
    frame = airframe or RotaryWingEnergy()
    distinct_logs(logs)
    flights: list[dict[str, Any]] = []
    windows: list[Window] = []
    notes = [f"{log.source}: {note}" for log in logs for note in log.notes]
    vehicles = sorted({log.system_id for log in logs if log.system_id is not None})
    if len(vehicles) > 1:
        notes.append(f"the logs come from {len(vehicles)} vehicles (MAVLink system ids "
                     f"{', '.join(map(str, vehicles))}): one fit for all assumes one airframe")
    in_wind = [log.wind is not None and np.isfinite(log.wind).any() for log in logs]
    for log in logs:
        spans = _flights(log)
        if not spans:
            raise InputError(f"{log.source}: no flight in this log (never in the air for "
                             f"{MIN_FLIGHT_S:g} s)")
        for lo, hi in spans:
            k = len(flights)
            used = log.used_wh
            flights.append({"log": log.source, "start_s": float(log.t[lo]),
                            "end_s": float(log.t[hi]),
                            "used_wh": float(used[hi] - used[lo])})
            windows += _windows(log, lo, hi, k, window_s, frame)
    if len(windows) < 3:
        total = sum(f["end_s"] - f["start_s"] for f in flights)
        raise InputError(f"calibrate: fewer than 3 windows of flight in all ({len(flights)} "
                         f"flights, {total:.0f} s in the air, windows of {window_s:g} s): "
                         "longer logs, or a shorter window")
    used = np.array([w.used_wh for w in windows])
    lin_x = np.array([[w.hover_s, w.metres] for w in windows])
    if lin_x[:, 1].max() <= 0:
        raise InputError(f"calibrate: no forward flight (ground speed above "
                         f"{HOVER_BELOW_MPS:g} m/s) in the logs: distance_cost cannot be fitted")
    if all(in_wind):
        basis = "air"
    elif not any(in_wind):
        basis = "ground"
        notes.append("the logs hold no wind estimate: distance_cost is per metre over the "
                     "ground (the same as through the air in still air only)")
    else:
        basis = "air"
        notes.append(f"{sum(not w for w in in_wind)} of {len(logs)} logs hold no wind "
                     "estimate: their metres are taken in still air")
    if lin_x[:, 0].max() <= 0:
        notes.append("no hover in the logs: hover_cost is fitted from nothing (0)")
    climbs = np.array([[w.climbed, w.descended] for w in windows])
    climbing = (climbs[:, 0].sum() >= MIN_CLIMB_M
                and int((climbs[:, 0] >= MIN_WINDOW_CLIMB_M).sum()) >= 3)
    if not climbing:
        notes.append(f"the logs climb {climbs[:, 0].sum():.0f} m in all, in "
                     f"{int((climbs[:, 0] >= MIN_WINDOW_CLIMB_M).sum())} windows of "
                     f"{MIN_WINDOW_CLIMB_M:g} m or more: too little to fit climb_cost (at least "
                     f"{MIN_CLIMB_M:g} m in 3 such windows, as flights over terrain hold): "
                     "no climb terms")
        lin_x_full = lin_x
    else:
        lin_x_full = np.column_stack([lin_x, climbs])
    linear_coef = _nnls(lin_x_full, used)
    rot_x = np.array([w.features for w in windows])
    climb_per_m = 0.0
    if climbing:  # the climb term first, the power curve on what is left
        climb_per_m = float(_nnls(np.column_stack([rot_x, climbs[:, 0]]), used)[3])
    rest = used - climb_per_m * climbs[:, 0]
    coeffs = _nnls(rot_x, rest)
    if coeffs[0] <= 0 or coeffs[1] <= 0:
        coeffs = _held_ratio(frame, rot_x, rest, windows, notes)
    rotary = _rotary_profile(frame, coeffs, notes)
    rot_full, coeffs_full = rot_x, coeffs
    if climbing:
        rot_full = np.column_stack([rot_x, climbs[:, 0]])
        coeffs_full = np.append(coeffs, climb_per_m)
        if rotary is not None and climb_per_m > 0:
            efficiency = frame.mass_kg * 9.80665 / (3600.0 * climb_per_m)
            rotary["climb_efficiency"] = min(float(efficiency), 1.0)
            if efficiency > 1:
                notes.append(f"rotary-wing: the climbs cost less than the potential energy "
                             f"they gain (an efficiency of {efficiency:.2f}): "
                             "climb_efficiency held at 1; check mass_kg")
        elif rotary is not None:
            notes.append("rotary-wing: the climbs cost nothing the power curve does not "
                         "explain: no climb term fitted")
    fit = {"linear": _quality(lin_x_full @ linear_coef, used),
           "rotary_wing": _quality(rot_full @ coeffs_full, used)}
    validation = _validate(windows, lin_x_full, rot_full, used, flights)
    for f in flights:
        f["duration_s"] = f["end_s"] - f["start_s"]
    linear = {"hover_cost": float(linear_coef[0]), "distance_cost": float(linear_coef[1])}
    if climbing:
        linear.update(climb_cost=float(linear_coef[2]), descent_cost=float(linear_coef[3]))
    return Calibration(linear=linear, rotary_wing=rotary, fit=fit, validation=validation,
                       flights=flights, windows=windows, notes=notes, distance_basis=basis)


def _flights(log: FlightLog) -> list[tuple[int, int]]:
    """Index spans [lo, hi] of the log in the air for at least MIN_FLIGHT_S."""
    air = log.in_air.astype(int)
    edges = np.flatnonzero(np.diff(np.concatenate(([0], air, [0]))))
    out = []
    for lo, hi in zip(edges[::2], edges[1::2] - 1, strict=True):
        if hi > lo and log.t[hi] - log.t[lo] >= MIN_FLIGHT_S:
            out.append((int(lo), int(hi)))
    return out


def _windows(log: FlightLog, lo: int, hi: int, flight: int, window_s: float,
             frame: RotaryWingEnergy) -> list[Window]:
    t = log.t[lo:hi + 1]
    used = log.used_wh[lo:hi + 1]
    velocity = np.nan_to_num(log.velocity[lo:hi + 1])
    wind = np.zeros_like(velocity) if log.wind is None else np.nan_to_num(log.wind[lo:hi + 1])
    speed = np.hypot(velocity[:, 0], velocity[:, 1])
    airspeed = np.hypot(velocity[:, 0] - wind[:, 0], velocity[:, 1] - wind[:, 1])
    feats = _features(frame, airspeed)  # (n, 3) battery watts per unit coefficient
    dt = np.diff(t)
    mid_speed = 0.5 * (speed[1:] + speed[:-1])
    # metres through the air (ground speed where the log has no wind): what
    # the linear model in wind charges distance_cost for (formats.md)
    mid_air = 0.5 * (airspeed[1:] + airspeed[:-1])
    mid_feat = 0.5 * (feats[1:] + feats[:-1])
    hovering = mid_speed < HOVER_BELOW_MPS
    # each sample interval in the window it starts in, kept when it ends there too
    # (intervals across a window's edge belong to neither)
    which = np.floor((t[:-1] - t[0]) / window_s).astype(np.int64)
    inside = t[1:] <= t[0] + (which + 1) * window_s + 1e-9
    if not inside.any():
        return []
    index = np.flatnonzero(inside)
    groups, first = np.unique(which[index], return_index=True)
    last = np.append(first[1:], len(index)) - 1
    k0, k1 = index[first], index[last]
    slot = np.searchsorted(groups, which[index])
    count = len(groups)

    def total(values: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.bincount(slot, weights=values[index], minlength=count).astype(float)

    hover_s = total(np.where(hovering, dt, 0.0))
    metres = total(np.where(hovering, 0.0, mid_air * dt))
    features = np.column_stack([total(mid_feat[:, j] * dt) for j in range(3)]) / 3600.0
    up, down = _climbs(log.altitude[lo:hi + 1])
    climbed, descended = total(up), total(down)
    return [Window(flight=flight, start_s=float(t[a]), end_s=float(t[b + 1]),
                   used_wh=float(used[b + 1] - used[a]), hover_s=float(h), metres=float(m),
                   features=f, climbed=float(c), descended=float(d))
            for a, b, h, m, f, c, d in zip(k0, k1, hover_s, metres, features, climbed,
                                           descended, strict=True)]


def _climbs(height: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Metres climbed and descended in each sample interval (n - 1 of each):
    the height's moves of more than :data:`CLIMB_DEADBAND_M` from the last
    turn, counted in the interval that completes them; 0 where the log has
    no height."""
    n = len(height)
    up, down = np.zeros(max(n - 1, 0)), np.zeros(max(n - 1, 0))
    finite = np.isfinite(height)
    if n < 2 or not finite.any():
        return up, down
    level = float(height[np.argmax(finite)])
    for k in range(1, n):
        h = height[k]
        if not np.isfinite(h):
            continue
        if h - level > CLIMB_DEADBAND_M:
            up[k - 1] = h - level
            level = h
        elif level - h > CLIMB_DEADBAND_M:
            down[k - 1] = level - h
            level = h
    return up, down


def _features(frame: RotaryWingEnergy, airspeed: NDArray[np.float64]) -> NDArray[np.float64]:
    """The three terms of Eq. (12) at each airspeed, unscaled: (1 + 3V^2/U^2),
    induced(V) and V^3 (watts per unit of c1, c2, c3)."""
    rho, area = frame.air_density, frame.disc_area_m2
    weight = frame.mass_kg * 9.80665
    tip = frame.rotor_speed_rad_s * frame.rotor_radius_m
    v0 = math.sqrt(weight / (2 * rho * area))
    x = airspeed**2 / (2 * v0**2)
    induced = np.sqrt(1.0 / (np.sqrt(1 + x**2) + x))
    return np.column_stack([1 + 3 * airspeed**2 / tip**2, induced, airspeed**3])


def _preset_coefficients(frame: RotaryWingEnergy) -> NDArray[np.float64]:
    """(c1, c2, c3) of ``frame`` itself: its profile, induced and parasite
    battery power (the inverse of :func:`_rotary_profile`)."""
    rho, s, area = frame.air_density, frame.solidity, frame.disc_area_m2
    omega, radius = frame.rotor_speed_rad_s, frame.rotor_radius_m
    weight = frame.mass_kg * 9.80665
    p0 = frame.profile_drag * rho * s * area * omega**3 * radius**3 / 8
    pi = (1 + frame.induced_correction) * weight**1.5 / math.sqrt(2 * rho * area)
    d = frame.fuselage_drag_ratio * rho * s * area / 2
    return np.array([p0, pi, d]) / frame.efficiency


def _held_ratio(frame: RotaryWingEnergy, rot_x: NDArray[np.float64],
                used: NDArray[np.float64], windows: list[Window],
                notes: list[str]) -> NDArray[np.float64]:
    """(c1, c2, c3) with c1 / c2 held at the airframe's, when the free fit
    puts profile or induced power at 0: over a narrow band of airspeeds the
    two terms are nearly proportional and the logs cannot tell them apart.
    Zeros when even that fails (the power does not follow the curve)."""
    preset = _preset_coefficients(frame)
    scale, parasite = _nnls(np.column_stack([rot_x[:, :2] @ preset[:2], rot_x[:, 2]]), used)
    if scale <= 0:
        notes.append("rotary-wing: the logs' power does not follow Eq. 12's curve (no "
                     "profile or induced power fits it): no rotary-wing profile; the linear "
                     "fit stands")
        return np.zeros(3)
    notes.append("rotary-wing: the logs do not separate profile from induced power (the "
                 "free fit gives one of them 0 W): their ratio is held at the airframe's "
                 f"(mass {frame.mass_kg:g} kg, rotor {frame.rotor_radius_m:g} m), their "
                 "sum and the parasite power are fitted")
    return np.array([scale * preset[0], scale * preset[1], parasite])


def _rotary_profile(frame: RotaryWingEnergy, c: NDArray[np.float64],
                    notes: list[str]) -> dict[str, Any] | None:
    """The fitted (c1, c2, c3) as RotaryWingEnergy parameters (module docstring)."""
    rho, s, area = frame.air_density, frame.solidity, frame.disc_area_m2
    omega, radius, eta = frame.rotor_speed_rad_s, frame.rotor_radius_m, frame.efficiency
    weight = frame.mass_kg * 9.80665
    p0, pi, d = c * eta
    if p0 <= 0 or pi <= 0:
        return None
    delta = 8 * p0 / (rho * s * area * omega**3 * radius**3)
    k = pi * math.sqrt(2 * rho * area) / weight**1.5 - 1.0
    if k <= 0:
        notes.append(f"rotary-wing: induced power below the ideal ({1 + k:.3f} of it): "
                     "induced_correction set to 1e-6; check mass_kg and disc_area_m2")
        k = 1e-6
    fitted = replace(frame, profile_drag=float(delta), induced_correction=float(k),
                     fuselage_drag_ratio=float(2 * d / (rho * s * area)))
    out = fitted.to_dict()
    out["fitted_power_w"] = {"profile_p0": float(p0), "induced_pi": float(pi),
                             "parasite_per_v3": float(d)}
    return out


def _nnls(x: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.float64]:
    from scipy.optimize import nnls

    scale = np.where(x.max(axis=0) > 0, x.max(axis=0), 1.0)  # columns of like size
    coef, _ = nnls(x / scale, y)
    return coef / scale


def _quality(predicted: NDArray[np.float64], used: NDArray[np.float64]) -> dict[str, float]:
    residual = used - predicted
    total = float(((used - used.mean()) ** 2).sum())
    return {"r2": 1.0 - float((residual**2).sum()) / total if total > 0 else 1.0,
            "rms_wh": float(np.sqrt((residual**2).mean())),
            "windows": len(used)}


def _validate(windows: list[Window], lin_x: NDArray[np.float64], rot_x: NDArray[np.float64],
              used: NDArray[np.float64], flights: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Each flight (or, with one, each half) predicted by a fit without it."""
    group = np.array([w.flight for w in windows])
    label = [f"flight {k + 1} ({f['log']})" for k, f in enumerate(flights)]
    if len(flights) == 1:
        group = (np.arange(len(windows)) >= len(windows) // 2).astype(int)
        label = ["first half of the flight", "second half of the flight"]
    out = []
    for g in np.unique(group):
        out_of, kept = group == g, group != g
        if kept.sum() < 2:
            continue
        row: dict[str, Any] = {"left_out": label[int(g)], "used_wh": float(used[out_of].sum())}
        for name, x in (("linear", lin_x), ("rotary_wing", rot_x)):
            predicted = float(x[out_of].sum(axis=0) @ _nnls(x[kept], used[kept]))
            row[f"{name}_wh"] = predicted
            row[f"{name}_error_pct"] = (100.0 * (predicted - row["used_wh"]) / row["used_wh"]
                                        if row["used_wh"] > 0 else float("nan"))
        out.append(row)
    return out


def airframe_from(args: dict[str, Any]) -> RotaryWingEnergy:
    """The rotary-wing preset with the given physical parameters (mass_kg...)."""
    known = {f.name for f in fields(RotaryWingEnergy)}
    chosen = {k: v for k, v in args.items() if k in known and v is not None}
    try:
        return RotaryWingEnergy(**chosen)
    except ValueError as exc:
        raise InputError(f"calibrate: {exc}") from None


def report(cal: Calibration, units: str = "Wh") -> str:
    """A short text report of a calibration."""
    scale = UNITS[units]
    lin, fit = cal.linear, cal.fit
    total_s = sum(f["duration_s"] for f in cal.flights)
    lines = [f"flights            {len(cal.flights)} ({total_s / 60:.1f} min in the air, "
             f"{fit['linear']['windows']} windows)",
             f"linear             hover_cost {lin['hover_cost'] * scale:.6g} {units}/s, "
             f"distance_cost {lin['distance_cost'] * scale:.6g} {units}/m "
             f"({'through the air' if cal.distance_basis == 'air' else 'over the ground'}) "
             f"(R^2 {fit['linear']['r2']:.3f}, RMS {fit['linear']['rms_wh']:.3g} Wh a window)"]
    if "climb_cost" in lin:
        lines.append(f"climbing           climb_cost {lin['climb_cost'] * scale:.6g} {units}/m, "
                     f"descent_cost {lin['descent_cost'] * scale:.6g} {units}/m (from "
                     f"{sum(w.climbed for w in cal.windows):.0f} m climbed)")
    if cal.rotary_wing is not None:
        rw = cal.rotary_wing
        lines.append(f"rotary-wing        profile_drag {rw['profile_drag']:.4g}, "
                     f"induced_correction {rw['induced_correction']:.4g}, "
                     f"fuselage_drag_ratio {rw['fuselage_drag_ratio']:.4g}"
                     + (f", climb_efficiency {rw['climb_efficiency']:.3g}"
                        if "climb_efficiency" in rw else "")
                     + f" (Wh; R^2 {fit['rotary_wing']['r2']:.3f})")
    for row in cal.validation:
        lines.append(f"left out: {row['left_out']}: used {row['used_wh']:.3g} Wh, predicted "
                     f"{row['linear_wh']:.3g} (linear, {row['linear_error_pct']:+.1f} %), "
                     f"{row['rotary_wing_wh']:.3g} (rotary-wing, "
                     f"{row['rotary_wing_error_pct']:+.1f} %)")
    lines += [f"note: {n}" for n in cal.notes]
    return "\n".join(lines)


def plot(cal: Calibration, path: str) -> None:
    """Measured against predicted power, window by window, over time."""
    from earlybird.plotting._figure import new_figure, save_figure

    fig = new_figure(figsize=(10, 4))
    ax = fig.add_subplot()
    offset = 0.0
    a, b = cal.linear["hover_cost"], cal.linear["distance_cost"]
    rot = None
    if cal.rotary_wing is not None:
        p = cal.rotary_wing["fitted_power_w"]
        eta = cal.rotary_wing["efficiency"]
        rot = np.array([p["profile_p0"], p["induced_pi"], p["parasite_per_v3"]]) / eta
    for k in sorted({w.flight for w in cal.windows}):
        ws = [w for w in cal.windows if w.flight == k]
        t = np.array([0.5 * (w.start_s + w.end_s) for w in ws]) - ws[0].start_s + offset
        span = np.array([max(w.end_s - w.start_s, 1e-9) for w in ws]) / 3600.0
        ax.plot(t, [w.used_wh for w in ws] / span, color="black", lw=1,
                label="measured" if k == 0 else None)
        ax.plot(t, [a * w.hover_s + b * w.metres for w in ws] / span, color="tab:blue", lw=1,
                label="linear" if k == 0 else None)
        if rot is not None:
            ax.plot(t, [w.features @ rot for w in ws] / span, color="tab:orange", lw=1,
                    label="rotary-wing" if k == 0 else None)
        offset = t[-1] + 30.0
    ax.set_xlabel("time in the air (s, flights end to end)")
    ax.set_ylabel("battery power (W)")
    ax.legend()
    fig.tight_layout()
    save_figure(fig, path)
