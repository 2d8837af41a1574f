"""Flight logs in: PX4 ULog (pyulog), MAVLink telemetry logs and ArduPilot
DataFlash logs (pymavlink).

:func:`read_log` turns a log into a :class:`FlightLog`: time series on the
log's own clock (seconds from its first sample) of what calibration and
the events of a round need, whatever the autopilot called them:

- battery: voltage and current (power = V I), or the energy consumed
  (ULog ``battery_status.discharged_mah`` times the voltage; MAVLink
  ``BATTERY_STATUS.energy_consumed`` or ``current_consumed``);
- position and velocity: ULog ``vehicle_local_position`` (north, east,
  down), MAVLink ``LOCAL_POSITION_NED``, or ``GLOBAL_POSITION_INT`` (lat,
  lon, velocities) projected on a local plane;
- wind estimates where logged (ULog ``wind_estimate``, MAVLink ``WIND``);
- whether the drone was in the air (ULog ``vehicle_land_detected``,
  MAVLink ``EXTENDED_SYS_STATE``, else armed and moving or above the ground).

Planar axes are x east and y north (formats.md), converted from NED.
Readers are imported lazily: ``pip install 'earlybird[logs]'``.
"""

from __future__ import annotations

import math
import os
import struct
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from earlybird.errors import InputError

LOG_SUFFIXES = {".ulg": "ulog", ".tlog": "tlog", ".bin": "dataflash"}
"""Known log kinds by file suffix (case-insensitive)."""


@dataclass
class FlightLog:
    """What a flight log says, resampled on its own clock (seconds)."""

    source: str
    kind: str
    t: NDArray[np.float64]
    """Sample times (s from the log's first sample), increasing."""
    xy: NDArray[np.float64]
    """(n, 2) position, x east and y north (m) in the log's local frame,
    or projected from lat/lon when ``lonlat`` is set."""
    velocity: NDArray[np.float64]
    """(n, 2) ground velocity (east, north), m/s."""
    altitude: NDArray[np.float64]
    """Height above the take-off point (m), or NaN."""
    in_air: NDArray[np.bool_]
    power_w: NDArray[np.float64] | None = None
    """Battery power V * I (W), or None if the log has no current."""
    energy_wh: NDArray[np.float64] | None = None
    """Energy used since the log began (Wh), or None."""
    wind: NDArray[np.float64] | None = None
    """(n, 2) the air's velocity (east, north), m/s, where the log estimates it."""
    lonlat: NDArray[np.float64] | None = None
    """(n, 2) lon/lat where the log has a global position."""
    system_id: int | None = None
    battery_wh: float | None = None
    """The battery's capacity where the log states it (Wh; the batteries'
    together when it has several)."""
    home_xy: NDArray[np.float64] | None = None
    """(2,) the home position the autopilot recorded, in the local frame of ``xy``."""
    notes: list[str] = field(default_factory=list)

    @property
    def used_wh(self) -> NDArray[np.float64]:
        """Energy used since the start (Wh): the integral of the power where the
        log has a current (finer than the counters, which count in 0.1 kJ or
        mAh), else the logged counter."""
        if self.power_w is None or not np.isfinite(self.power_w).any():
            assert self.energy_wh is not None
            return np.nan_to_num(self.energy_wh)
        power = np.nan_to_num(self.power_w)
        steps = np.diff(self.t) * 0.5 * (power[1:] + power[:-1]) / 3600.0
        return np.concatenate(([0.0], np.cumsum(steps)))


def distinct_logs(logs: list[FlightLog] | tuple[FlightLog, ...] | Any) -> None:
    """Refuse one flight's log given twice (it would count as two flights):
    the same clock, the same first and last positions, the same energy."""
    seen: dict[Any, str] = {}
    for log in logs:
        finite = np.flatnonzero(np.isfinite(log.xy[:, 0]))
        ends = tuple(np.round(log.xy[finite[[0, -1]]], 3).ravel()) if len(finite) else ()
        used = (log.used_wh if log.power_w is not None or log.energy_wh is not None
                else np.zeros(0))
        key = (log.kind, len(log.t), round(float(log.t[-1]), 6) if len(log.t) else 0.0, ends,
               round(float(used[-1]), 9) if len(used) else None)
        if key in seen:
            raise InputError(f"{log.source}: the same flight as {seen[key]} (a log given "
                             "twice?)")
        seen[key] = log.source


CORRUPT_LOG_ERRORS = (OSError, EOFError, ValueError, struct.error, IndexError, KeyError,
                      OverflowError)
"""What pyulog and pymavlink raise on a truncated or garbled log (short
reads, bad headers, unpacking past the end, a message type missing from its
definitions), besides their own exception classes (:func:`_corrupt_log_errors`):
told to the user as one line naming the file. Anything else is a bug in a
reader and is not dressed up as a corrupt log."""


def _corrupt_log_errors(kind: str) -> tuple[type[BaseException], ...]:
    """:data:`CORRUPT_LOG_ERRORS` and the exception class of ``kind``'s library."""
    extra: list[type[BaseException]] = []
    try:
        if kind == "ulog":
            from pyulog.exceptions import ULogException

            extra.append(ULogException)
        else:
            from pymavlink.dialects.v20.ardupilotmega import MAVError

            extra.append(MAVError)
    except ImportError:  # the reader's own import says what to install
        pass
    return (*CORRUPT_LOG_ERRORS, *extra)


def read_log(path: str | os.PathLike[str], *, need_battery: bool = True,
             need_position: bool = True) -> FlightLog:
    """Read a flight log: PX4 ``.ulg``, MAVLink telemetry ``.tlog`` or ArduPilot
    DataFlash ``.bin`` (:data:`LOG_SUFFIXES`).

    Parameters
    ----------
    path
        The log's file; its suffix names its kind.
    need_battery
        Refuse a log without battery power or consumed energy (calibration
        needs it; the events of a round do not).
    need_position
        Refuse a log without a position (local or global).

    Returns
    -------
    FlightLog
        Its samples on one clock, in metres around its home.

    Raises
    ------
    InputError
        In one line naming the file: an unknown kind, an unreadable log, or
        what a use needs and the log lacks (battery, position).
    """
    source = str(path)
    if Path(path).is_dir():
        raise InputError(f"{source}: a folder, not a flight log")
    if not Path(path).is_file():
        raise InputError(f"{source}: no such file")
    kind = LOG_SUFFIXES.get(Path(path).suffix.lower())
    if kind is None:
        raise InputError(f"{source}: not a known flight log (known: "
                         f"{', '.join(sorted(LOG_SUFFIXES))})")
    readers = {"ulog": _read_ulog, "tlog": _read_tlog, "dataflash": _read_dataflash}
    try:
        log = readers[kind](path, source)
    except InputError:
        raise
    except ImportError as exc:
        raise InputError(f"{source}: reading {kind} logs needs {exc.name} "
                         "(pip install 'earlybird[logs]')") from None
    except _corrupt_log_errors(kind) as exc:  # a corrupt log: the reader's own complaint, one line
        raise InputError(f"{source}: cannot read this {kind} log ({type(exc).__name__}: "
                         f"{str(exc).splitlines()[0] if str(exc) else 'no detail'})") from None
    missing = []
    if need_battery and log.power_w is None and log.energy_wh is None:
        missing.append("battery (voltage and current, or the energy consumed)")
    if need_position and not np.isfinite(log.xy).any():
        missing.append("position (local or global)")
    if missing:
        raise InputError(f"{source}: the log has no {' and no '.join(missing)}")
    return log


# -- PX4 ULog ---------------------------------------------------------------


def _read_ulog(path: Any, source: str) -> FlightLog:
    from pyulog import ULog

    names = ["battery_status", "vehicle_local_position", "vehicle_global_position",
             "wind_estimate", "wind", "vehicle_land_detected", "vehicle_status",
             "home_position"]
    ulog = ULog(str(path), names, disable_str_exceptions=True)
    start = ulog.start_timestamp

    def topic(name: str, instance: int = 0) -> dict[str, NDArray[Any]] | None:
        for d in ulog.data_list:
            if d.name == name and d.multi_id == instance:
                return d.data
        return None

    def secs(data: dict[str, NDArray[Any]]) -> NDArray[np.float64]:
        return (data["timestamp"].astype(np.int64) - start) / 1e6

    local, battery = topic("vehicle_local_position"), topic("battery_status")
    clocks = [secs(d) for d in (local, battery) if d is not None and len(d["timestamp"])]
    if not clocks:
        return _empty(source, "ulog")
    t = np.unique(np.concatenate(clocks))
    out = _empty(source, "ulog", t)
    if local is not None:
        tl = secs(local)
        out.xy = np.column_stack([_at(t, tl, local["y"]), _at(t, tl, local["x"])])  # NED
        out.velocity = np.column_stack([_at(t, tl, local["vy"]), _at(t, tl, local["vx"])])
        out.altitude = _at(t, tl, -(local["z"] - local["z"][0]))
    packs = [d.data for d in ulog.data_list if d.name == "battery_status" and len(
        d.data["timestamp"]) and np.nanmax(d.data["voltage_v"].astype(float), initial=0) > 0]
    if len(packs) > 1:  # batteries in parallel: their power, counters and capacity add up
        out.notes.append(f"{len(packs)} batteries (battery_status instances 0-{len(packs) - 1}): "
                         "their power, energy used and capacity are added")
    for k, pack in enumerate(packs):
        part = _empty(source, "ulog", t)
        tb = secs(pack)
        volts = pack["voltage_v"].astype(float)
        amps = pack["current_a"].astype(float)
        amps = np.where(amps < 0, np.nan, amps)  # -1: not measured
        _battery_power(part, t, tb, volts, amps, f"battery_status[{k}].current_a")
        mah = pack.get("discharged_mah")
        if mah is not None and np.any(mah > 0):
            part.energy_wh = _at(t, tb, (mah - mah[0]) * np.nanmean(volts) / 1000.0)
        cap = pack.get("capacity")
        if cap is not None and np.nanmax(cap) > 0:
            part.battery_wh = float(np.nanmax(cap)) * float(np.nanmean(volts)) / 1000.0
        out.notes += part.notes
        for name in ("power_w", "energy_wh", "battery_wh"):
            mine, theirs = getattr(out, name), getattr(part, name)
            if theirs is not None:
                setattr(out, name, theirs if mine is None else mine + theirs)
    home = topic("home_position")
    if home is not None and len(home["timestamp"]):
        out.home_xy = np.array([float(home["y"][-1]), float(home["x"][-1])])  # NED
    wind = topic("wind_estimate") or topic("wind")
    if wind is not None and len(wind["timestamp"]):
        tw = secs(wind)
        out.wind = np.column_stack([_at(t, tw, wind["windspeed_east"]),
                                    _at(t, tw, wind["windspeed_north"])])
    land = topic("vehicle_land_detected")
    if land is not None and len(land["timestamp"]):
        out.in_air = _at(t, secs(land), 1.0 - land["landed"].astype(float), "previous") > 0.5
    else:
        status = topic("vehicle_status")
        armed = (_at(t, secs(status), (status["arming_state"] == 2).astype(float), "previous")
                 > 0.5) if status is not None else np.ones(len(t), dtype=bool)
        out.in_air = armed & _moving(out, armed)
    return out


# -- MAVLink telemetry logs ---------------------------------------------------


def _read_tlog(path: Any, source: str) -> FlightLog:
    kinds = ["SYS_STATUS", "BATTERY_STATUS", "LOCAL_POSITION_NED", "GLOBAL_POSITION_INT",
             "HEARTBEAT", "WIND", "EXTENDED_SYS_STATE", "HOME_POSITION"]
    frames = _tlog_messages(path, kinds)
    if not any(len(table["_t"]) for table in frames.values()):
        raise InputError(f"{source}: no MAVLink frame of a flight in it (HEARTBEAT, "
                         "SYS_STATUS, positions...): not a telemetry log")
    beats = frames["HEARTBEAT"]
    # not a ground station, an onboard computer, a gimbal, a camera or an ADS-B unit
    vehicle = ~np.isin(beats["type"], (6, 18, 26, 30, 27))
    vehicles = sorted({int(v) for v in beats["_sysid"][vehicle]})
    if len(vehicles) > 1:
        raise InputError(f"{source}: the log holds {len(vehicles)} vehicles (MAVLink system "
                         f"ids {', '.join(map(str, vehicles))}): one log per drone")
    system_id = vehicles[0] if vehicles else None
    _in_order(source, frames)
    rows: dict[str, dict[str, NDArray[Any]]] = {}
    for kind, table in frames.items():  # the autopilot's, not a camera's or a gimbal's
        keep = np.isin(table["_compid"], (0, 1)) if kind != "HEARTBEAT" else vehicle
        if system_id is not None:
            keep &= table["_sysid"] == system_id
        rows[kind] = {k: v[keep] for k, v in table.items()}
    clocks = np.concatenate([rows[k]["_t"] for k in ("SYS_STATUS", "BATTERY_STATUS",
                                                     "LOCAL_POSITION_NED",
                                                     "GLOBAL_POSITION_INT")])
    if not len(clocks):
        return _empty(source, "tlog")
    origin = float(clocks.min())
    t = np.unique(clocks - origin)
    out = _empty(source, "tlog", t)
    out.system_id = system_id

    def series(kind: str, *fields: str) -> tuple[NDArray[np.float64], list[NDArray[Any]]]:
        table = rows[kind]
        return table["_t"] - origin, [table[f].astype(float) for f in fields]

    if len(rows["LOCAL_POSITION_NED"]["_t"]):
        tl, (x, y, z, vx, vy) = series("LOCAL_POSITION_NED", "x", "y", "z", "vx", "vy")
        out.xy = np.column_stack([_at(t, tl, y), _at(t, tl, x)])
        out.velocity = np.column_stack([_at(t, tl, vy), _at(t, tl, vx)])
        out.altitude = _at(t, tl, -(z - z[0]))
    if len(rows["GLOBAL_POSITION_INT"]["_t"]):
        tg, (lat, lon, rel, vx, vy) = series("GLOBAL_POSITION_INT", "lat", "lon",
                                             "relative_alt", "vx", "vy")
        ok = (lat != 0) | (lon != 0)
        if ok.any():
            out.lonlat = np.column_stack([_at(t, tg[ok], lon[ok] / 1e7),
                                          _at(t, tg[ok], lat[ok] / 1e7)])
            if not np.isfinite(out.xy).any():  # a local plane about the first fix
                lon0, lat0 = out.lonlat[0]
                k = math.cos(math.radians(lat0))
                out.xy = np.column_stack([(out.lonlat[:, 0] - lon0) * 111_320.0 * k,
                                          (out.lonlat[:, 1] - lat0) * 110_574.0])
                out.velocity = np.column_stack([_at(t, tg, vy / 100.0), _at(t, tg, vx / 100.0)])
                out.altitude = _at(t, tg, rel / 1000.0)
    if len(rows["SYS_STATUS"]["_t"]):
        ts, (mv, ca) = series("SYS_STATUS", "voltage_battery", "current_battery")
        good = (ca >= 0) & (mv > 0) & (mv < 65535)
        if good.any():  # (-1 and 65535: not measured)
            _battery_power(out, t, ts, np.where(good, mv / 1000.0, np.nan), ca / 100.0,
                           "SYS_STATUS.current_battery")
    if len(rows["BATTERY_STATUS"]["_t"]):
        tb, (hj, mah) = series("BATTERY_STATUS", "energy_consumed", "current_consumed")
        if np.any(hj > 0):
            out.energy_wh = _at(t, tb, (hj - hj[0]) * 100.0 / 3600.0)
        elif np.any(mah > 0) and out.power_w is not None and len(rows["SYS_STATUS"]["_t"]):
            _, (mv,) = series("SYS_STATUS", "voltage_battery")
            volts = float(np.median(mv[(mv > 0) & (mv < 65535)])) / 1000.0
            out.energy_wh = _at(t, tb, (mah - mah[0]) * volts / 1000.0)
    if len(rows["WIND"]["_t"]):
        tw, (direction, speed) = series("WIND", "direction", "speed")
        rad = np.radians(direction)  # where it blows from, clockwise from north
        out.wind = np.column_stack([_at(t, tw, -speed * np.sin(rad)),
                                    _at(t, tw, -speed * np.cos(rad))])
    if len(rows["HOME_POSITION"]["_t"]):
        _, (hx, hy) = series("HOME_POSITION", "x", "y")
        out.home_xy = np.array([hy[-1], hx[-1]])  # NED
    if len(rows["EXTENDED_SYS_STATE"]["_t"]):
        te, (landed,) = series("EXTENDED_SYS_STATE", "landed_state")
        out.in_air = _at(t, te, (landed >= 2).astype(float), "previous") > 0.5
    else:
        armed = np.ones(len(t), dtype=bool)
        if len(rows["HEARTBEAT"]["_t"]):
            th, (mode,) = series("HEARTBEAT", "base_mode")
            armed = _at(t, th, ((mode.astype(int) & 128) > 0).astype(float), "previous") > 0.5
        out.in_air = armed & _moving(out, armed)
    return out


def _in_order(source: str, frames: Mapping[str, Mapping[str, NDArray[Any]]]) -> None:
    """Refuse a log whose clock runs backwards (two logs spliced, a clock reset):
    its samples would be put in the wrong order."""
    for kind, table in frames.items():
        stamps = np.asarray(table["_t"], dtype=float)
        back = np.flatnonzero(np.diff(stamps) < -1.0)  # (a second of jitter is allowed)
        if len(back):
            at = float(stamps[back[0]] - stamps.min())
            raise InputError(f"{source}: its clock runs backwards ({kind} at {at:.1f} s into "
                             "the log jumps back): two logs spliced, or a clock reset; one "
                             "flight's log, in order")


_NUMPY = {"B": "u1", "b": "i1", "H": "<u2", "h": "<i2", "I": "<u4", "i": "<i4", "Q": "<u8",
          "q": "<i8", "f": "<f4", "d": "<f8", "c": "S1", "s": "S1"}


def _tlog_messages(path: Any, kinds: list[str]) -> dict[str, dict[str, NDArray[Any]]]:
    """The messages of ``kinds`` in a telemetry log, as columns per field plus
    ``_t`` (s), ``_sysid`` and ``_compid``.

    A ``.tlog`` is each MAVLink frame after its 8-byte big-endian time (us).
    The frames are walked by their headers (MAVLink 1 and 2, signed or not);
    the payloads of the kinds asked for are decoded all at once with numpy,
    field by field as pymavlink's definitions (ardupilotmega, which includes
    common) lay them out, MAVLink 2's truncated zeros restored. Frames are
    not CRC-checked: a ground station records those it accepted.
    """
    import re

    from pymavlink.dialects.v20 import ardupilotmega as mavlink

    classes = {getattr(mavlink, f"MAVLINK_MSG_ID_{k}"): mavlink.mavlink_map[
        getattr(mavlink, f"MAVLINK_MSG_ID_{k}")] for k in kinds}
    data = Path(path).read_bytes()
    where: dict[int, list[int]] = {m: [] for m in classes}
    heads: dict[int, list[int]] = {m: [] for m in classes}
    i, end = 0, len(data)
    while i + 8 + 8 <= end:
        magic = data[i + 8]
        if magic == 0xFD:
            length, flags = data[i + 9], data[i + 10]
            msgid = data[i + 15] | data[i + 16] << 8 | data[i + 17] << 16
            head, size = 10, 12 + length + (13 if flags & 1 else 0)
        elif magic == 0xFE:
            length, msgid, head, size = data[i + 9], data[i + 13], 6, 8 + data[i + 9]
        else:  # not a frame: resynchronise where the next magic byte could start one
            found = [k for k in (data.find(b"\xfd", i + 9), data.find(b"\xfe", i + 9))
                     if k >= 0]
            if not found:
                break
            i = min(found) - 8
            continue
        if i + 8 + size > end:
            break
        if msgid in where:
            where[msgid].append(i)
            heads[msgid].append(head)
        i += 8 + size
    buffer = np.frombuffer(data, dtype=np.uint8)
    out: dict[str, dict[str, NDArray[Any]]] = {}
    for msgid, cls in classes.items():
        starts = np.asarray(where[msgid], dtype=np.int64)
        fmt = cls.unpacker.format
        codes = re.findall(r"(\d*)([a-zA-Z])", fmt.lstrip("<"))
        fields = []
        for name, (count, code) in zip(cls.ordered_fieldnames, codes, strict=True):
            base = _NUMPY[code]
            fields.append((name, base, (int(count),)) if count and code not in "cs"
                          else (name, f"S{count or 1}" if code in "cs" else base))
        dtype = np.dtype(fields)
        table: dict[str, NDArray[Any]] = {}
        if len(starts):
            stamp = buffer[starts[:, None] + np.arange(8)].astype(np.uint64)
            shifts = (np.arange(7, -1, -1) * 8).astype(np.uint64)
            table["_t"] = (stamp << shifts).sum(axis=1).astype(float) / 1e6
            v2 = buffer[starts + 8] == 0xFD
            offset = np.where(v2, 5, 3)
            table["_sysid"] = buffer[starts + 8 + offset].astype(int)
            table["_compid"] = buffer[starts + 9 + offset].astype(int)
            lengths = buffer[starts + 9].astype(int)
            payload_at = starts + 8 + np.asarray(heads[msgid])
            full = np.zeros((len(starts), dtype.itemsize), dtype=np.uint8)
            columns = np.arange(dtype.itemsize)
            take = columns[None, :] < lengths[:, None]
            index = np.minimum(payload_at[:, None] + columns[None, :], len(buffer) - 1)
            full[take] = buffer[index][take]
            records = full.view(dtype).reshape(-1)
            for name in cls.ordered_fieldnames:
                table[name] = records[name]
        else:
            table["_t"] = np.zeros(0)
            table["_sysid"] = table["_compid"] = np.zeros(0, dtype=int)
            for name in cls.ordered_fieldnames:
                table[name] = np.zeros(0)
        out[cls.msgname] = table
    return out


# -- ArduPilot DataFlash -------------------------------------------------------


def _read_dataflash(path: Any, source: str) -> FlightLog:
    """An ArduPilot DataFlash log (``.bin``) through pymavlink's DFReader:
    ``BAT`` (Volt, Curr, EnrgTot Wh or CurrTot mAh), ``XKF1`` (the EKF's PN,
    PE, PD and VN, VE; ``NKF1`` on older firmware), else ``POS``/``GPS``,
    ``XKF2`` (VWN, VWE: wind), ``ARM`` (ArmState) and the ``SYSID_THISMAV``
    parameter for the MAVLink system id."""
    from pymavlink import DFReader

    if Path(path).read_bytes()[:2] != bytes([0xA3, 0x95]):
        raise InputError(f"{source}: not an ArduPilot DataFlash log (no 0xA3 0x95 header)")
    log = DFReader.DFReader_binary(str(path), zero_time_base=False)
    kinds = ["BAT", "XKF1", "NKF1", "XKF2", "NKF2", "POS", "GPS", "ARM", "PARM", "ORGN"]
    rows: dict[str, list[Any]] = {k: [] for k in kinds}
    system_id = None
    while True:
        msg = log.recv_match(type=kinds)
        if msg is None:
            break
        kind = msg.get_type()
        if kind == "PARM":
            if msg.Name == "SYSID_THISMAV":
                system_id = int(msg.Value)
            continue
        if kind in ("XKF1", "NKF1", "XKF2", "NKF2") and getattr(msg, "C", 0) != 0:
            continue  # the first EKF core only
        rows[kind].append(msg)
    _in_order(source, {k: {"_t": np.array([m.TimeUS / 1e6 for m in rows[k]])}
                       for k in ("BAT", "XKF1", "NKF1", "POS", "GPS")})
    clocks = [m.TimeUS / 1e6 for k in ("BAT", "XKF1", "NKF1", "POS", "GPS") for m in rows[k]]
    if not clocks:
        return _empty(source, "dataflash")
    origin = min(clocks)
    t = np.unique(np.asarray(clocks) - origin)
    out = _empty(source, "dataflash", t)
    out.system_id = system_id

    def series(kind: str, *fields: str) -> tuple[NDArray[np.float64], list[NDArray[Any]]]:
        times = np.array([m.TimeUS / 1e6 - origin for m in rows[kind]])
        return times, [np.array([float(getattr(m, f)) for m in rows[kind]]) for f in fields]

    ekf = "XKF1" if rows["XKF1"] else "NKF1"
    if rows[ekf]:
        te, (pn, pe, pd, vn, ve) = series(ekf, "PN", "PE", "PD", "VN", "VE")
        out.xy = np.column_stack([_at(t, te, pe), _at(t, te, pn)])
        out.velocity = np.column_stack([_at(t, te, ve), _at(t, te, vn)])
        out.altitude = _at(t, te, -(pd - pd[0]))
    if rows["POS"]:
        tp, (lat, lon, alt) = series("POS", "Lat", "Lng", "Alt")
        out.lonlat = np.column_stack([_at(t, tp, lon), _at(t, tp, lat)])
    packs = sorted({int(getattr(m, "Inst", getattr(m, "Instance", 0))) for m in rows["BAT"]})
    if len(packs) > 1:
        out.notes.append(f"{len(packs)} batteries (BAT instances {', '.join(map(str, packs))}): "
                         "their power and energy used are added")
    every = rows["BAT"]
    for pack in packs:
        rows["BAT"] = [m for m in every
                       if int(getattr(m, "Inst", getattr(m, "Instance", 0))) == pack]
        part = _empty(source, "dataflash", t)
        tb, (volts, amps) = series("BAT", "Volt", "Curr")
        if np.any(np.nan_to_num(amps) != 0):
            _battery_power(part, t, tb, volts, amps, f"BAT[{pack}].Curr" if len(packs) > 1
                           else "BAT.Curr")
        if hasattr(rows["BAT"][0], "EnrgTot"):
            _, (wh,) = series("BAT", "EnrgTot")
            if np.any(wh > 0):
                part.energy_wh = _at(t, tb, wh - wh[0])
        out.notes += part.notes
        for name in ("power_w", "energy_wh"):
            mine, theirs = getattr(out, name), getattr(part, name)
            if theirs is not None:
                setattr(out, name, theirs if mine is None else mine + theirs)
    origins = {int(m.Type): m for m in rows["ORGN"]}  # 0: the EKF origin, 1: home
    if 0 in origins and 1 in origins:
        lat0 = float(origins[0].Lat)
        out.home_xy = np.array([
            (float(origins[1].Lng) - float(origins[0].Lng)) * 111_320.0
            * math.cos(math.radians(lat0)), (float(origins[1].Lat) - lat0) * 110_574.0])
    wind = "XKF2" if rows["XKF2"] else "NKF2"
    if rows[wind]:
        tw, (wn, we) = series(wind, "VWN", "VWE")
        out.wind = np.column_stack([_at(t, tw, we), _at(t, tw, wn)])
    armed = np.ones(len(t), dtype=bool)
    if rows["ARM"]:  # state changes: disarmed before the first one that arms
        ta, (state,) = series("ARM", "ArmState")
        ta, state = np.concatenate(([-np.inf], ta)), np.concatenate(([0.0], state))
        armed = _at(t, ta, (state > 0).astype(float), "previous") > 0.5
    out.in_air = armed & _moving(out, armed)
    return out


# -- helpers ------------------------------------------------------------------


def _battery_power(out: FlightLog, t: NDArray[np.float64], ts: NDArray[np.float64],
                   volts: NDArray[np.float64], amps: NDArray[np.float64], what: str) -> None:
    """``out.power_w`` from battery samples, read between those that have both
    a voltage and a current; how many lacked one goes into ``out.notes``."""
    power = volts * amps
    exists = np.isfinite(power)
    if not exists.any():
        return
    out.power_w = _at(t, ts, power)
    missing = int((~exists).sum())
    if missing:
        out.notes.append(f"{what}: {missing} of {len(power)} samples "
                         f"({100.0 * missing / len(power):.0f} %) have no value: the power "
                         "is read between those that have one")



def _empty(source: str, kind: str, t: NDArray[np.float64] | None = None) -> FlightLog:
    t = np.zeros(0) if t is None else t
    nan2 = np.full((len(t), 2), np.nan)
    return FlightLog(source=source, kind=kind, t=t, xy=nan2, velocity=nan2.copy(),
                     altitude=np.full(len(t), np.nan), in_air=np.zeros(len(t), dtype=bool))


def _at(t: NDArray[np.float64], ts: NDArray[np.float64], values: Any,
        how: str = "linear") -> NDArray[np.float64]:
    """``values`` sampled at ``ts`` read at times ``t`` (linear, or the
    previous sample for states), over the samples that exist (NaN ones are
    skipped); NaN outside the samples' span."""
    ts = np.asarray(ts, dtype=float)
    values = np.asarray(values, dtype=float)
    exists = np.isfinite(values) & np.isfinite(ts)  # a NaN sample is a missing one, not a 0
    ts, values = ts[exists], values[exists]
    if len(ts) == 0:
        return np.full(len(t), np.nan)
    order = np.argsort(ts, kind="stable")
    ts, values = ts[order], values[order]
    if how == "previous":
        k = np.searchsorted(ts, t, side="right") - 1
        return np.where(k >= 0, values[np.clip(k, 0, len(ts) - 1)], values[0])
    out = np.interp(t, ts, values)
    return np.where((t < ts[0] - 1.0) | (t > ts[-1] + 1.0), np.nan, out)


def _moving(log: FlightLog, armed: NDArray[np.bool_] | None = None) -> NDArray[np.bool_]:
    """In the air, for logs that do not say: more than 1 m above the ground
    (the height while disarmed, else the lowest) or faster than 0.5 m/s."""
    height = log.altitude
    ground = 0.0
    if np.isfinite(height).any():
        resting = np.isfinite(height) & (~armed if armed is not None else False)
        ground = float(np.median(height[resting])) if np.any(resting) else float(
            np.nanmin(height))
    high = np.nan_to_num(height - ground, nan=0.0) > 1.0
    fast = np.nan_to_num(np.hypot(log.velocity[:, 0], log.velocity[:, 1]), nan=0.0) > 0.5
    return high | fast


def write_tlog(path: str | os.PathLike[str], t: Any, xy: Any, velocity: Any, *,
               power_w: Any = None, voltage_v: float = 22.2, wind: Any = None,
               armed: Any = None, system_id: int = 1, start_us: int = 1_700_000_000_000_000,
               lonlat: Any = None, battery: bool = True, position: bool = True,
               home: Any = None, altitude: Any = None) -> None:
    """Write a MAVLink telemetry log (``.tlog``: each message after its 8-byte
    big-endian microsecond time) with pymavlink's own encoder, as a ground
    station records one: HEARTBEAT (armed), SYS_STATUS (voltage, current),
    BATTERY_STATUS (energy consumed), LOCAL_POSITION_NED, optionally
    GLOBAL_POSITION_INT (``lonlat``) and WIND. ``xy`` and ``velocity`` are
    (east, north); ``wind`` the air's velocity (east, north); ``home`` (east,
    north) a HOME_POSITION in the local frame; ``altitude`` the height above
    the take-off point (default 10 m while armed). ``battery`` and
    ``position`` False leave those messages out. For tests and benchmarks:
    flights whose energy model is known."""
    import struct

    from pymavlink.dialects.v20 import ardupilotmega as mavlink

    t = np.asarray(t, dtype=float)
    xy, velocity = np.asarray(xy, dtype=float), np.asarray(velocity, dtype=float)
    n = len(t)
    power = np.zeros(n) if power_w is None else np.asarray(power_w, dtype=float)
    armed = np.ones(n, dtype=bool) if armed is None else np.asarray(armed, dtype=bool)
    height = (np.where(armed, 10.0, 0.0) if altitude is None
              else np.asarray(altitude, dtype=float))
    mav = mavlink.MAVLink(None, srcSystem=system_id, srcComponent=1)
    used_j = np.concatenate(([0.0], np.cumsum(np.diff(t) * 0.5 * (power[1:] + power[:-1]))))
    with open(path, "wb") as out:
        def put(k: int, msg: Any) -> None:
            out.write(struct.pack(">Q", start_us + int(round(t[k] * 1e6))) + msg.pack(mav))

        for k in range(n):
            ms = int(round(t[k] * 1000)) & 0xFFFFFFFF
            if k % 10 == 0:
                base = 1 | (128 if armed[k] else 0)
                put(k, mavlink.MAVLink_heartbeat_message(2, 3, base, 0, 4, 3))
            if home is not None and k % 50 == 0:
                put(k, mavlink.MAVLink_home_position_message(
                    0, 0, 0, float(home[1]), float(home[0]), 0.0, [1.0, 0.0, 0.0, 0.0],
                    0.0, 0.0, 0.0))
            amps = power[k] / voltage_v
            if battery:
                put(k, mavlink.MAVLink_sys_status_message(
                    0, 0, 0, 500, int(round(voltage_v * 1000)), int(round(amps * 100)), -1,
                    0, 0, 0, 0, 0, 0))
                put(k, mavlink.MAVLink_battery_status_message(
                    0, 1, 1, 2500, [int(voltage_v * 1000)] + [65535] * 9,
                    int(round(amps * 100)), int(used_j[k] / 3600.0 / voltage_v * 1000),
                    int(used_j[k] / 100.0), -1))
            if position:
                put(k, mavlink.MAVLink_local_position_ned_message(
                    ms, float(xy[k, 1]), float(xy[k, 0]), -float(height[k]),
                    float(velocity[k, 1]), float(velocity[k, 0]), 0.0))
            if lonlat is not None:
                put(k, mavlink.MAVLink_global_position_int_message(
                    ms, int(round(lonlat[k][1] * 1e7)), int(round(lonlat[k][0] * 1e7)), 10_000,
                    int(round(height[k] * 1000)), int(velocity[k, 1] * 100),
                    int(velocity[k, 0] * 100), 0, 0))
            if wind is not None:
                we, wn = (float(v) for v in np.asarray(wind, dtype=float).reshape(-1, 2)[
                    min(k, len(np.asarray(wind).reshape(-1, 2)) - 1)])
                speed = math.hypot(we, wn)
                direction = math.degrees(math.atan2(-we, -wn)) % 360.0  # where it comes from
                put(k, mavlink.MAVLink_wind_message(direction, speed, 0.0))


def simulate_flight(scenario: Any, drone: int, flight: Any, *, hz: float = 1.0,
                    stop_after: int | None = None, wind: Any = None,
                    airframe: Any = None) -> dict[str, Any]:
    """What a log of drone ``drone`` flying ``flight`` (target indices) would
    hold: arguments for :func:`write_tlog` (``t``, ``xy``, ``velocity``,
    ``power_w``, ``armed``, ``wind``), the local frame's origin at the depot.

    The drone stands 10 s on the ground, flies every leg along its path
    (around the no-fly zones: :meth:`Legs.path`) at its ground speed, holds
    over each target its ``hover_s`` and one second more, and lands at home
    (``stop_after`` targets: an aborted flight turns back there). Its battery
    power is the rotary-wing model's at the airspeed in ``wind`` (the air's
    (east, north) velocity; the scenario's nominal wind of round 1 when
    None). Over terrain it climbs ``agl_m`` at 2 m/s after the take-off,
    follows the ground at ``agl_m`` and descends before landing, climbing
    with the power m g v_z / efficiency on top (``altitude``: its height
    above the take-off point). For sample logs and tests: flights whose
    truth is known.
    """
    from earlybird.model.energy import RotaryWingEnergy

    frame = airframe or RotaryWingEnergy()
    spec = scenario.drones[drone]
    if wind is None:
        wind = (np.array(scenario.wind.at(0).nominal.velocity) if scenario.wind is not None
                else np.zeros(2))
    wind = np.asarray(wind, dtype=float)
    depot = scenario.depot_node(drone)
    stops = [int(i) for i in list(flight)[:stop_after]]
    nodes = [depot, *stops, scenario.end_node(drone)]
    step = 1.0 / hz
    t, xy, v, air = [0.0], [np.asarray(spec.depot, float)], [np.zeros(2)], [False]

    def stay(seconds: float, armed: bool) -> None:
        for _ in range(max(1, int(round(seconds * hz)))):
            t.append(t[-1] + step)
            xy.append(xy[-1])
            v.append(np.zeros(2))
            air.append(armed)

    stay(10.0, False)
    terrain = scenario.terrain
    vertical = 0  # samples of the take-off climb (over terrain)
    if terrain is not None:
        vertical = max(1, int(round(terrain.agl_m / 2.0 * hz)))
        stay(vertical / hz, True)
    for a, b in zip(nodes[:-1], nodes[1:], strict=True):
        path = scenario.legs.path(a, b)
        for p, q in zip(path[:-1], path[1:], strict=True):
            leg = q - p
            count = max(1, int(np.ceil(np.hypot(*leg) / spec.speed_mps * hz)))
            for k in range(1, count + 1):
                t.append(t[-1] + step)
                xy.append(p + leg * k / count)
                v.append(leg / (count * step))
                air.append(True)
        if b != depot:
            stay(float(scenario.hover_s[b]) + 1.0, True)
    landing = len(t)
    if terrain is not None:
        stay(vertical / hz, True)
    stay(10.0, False)
    velocity = np.array(v)
    armed = np.array(air)
    airspeed = np.hypot(*(velocity - np.where(armed[:, None], wind, 0.0)).T)
    power = np.where(armed, frame.power_w(airspeed) / frame.efficiency, 0.0)
    out = {"t": np.array(t), "xy": np.array(xy) - np.asarray(spec.depot, float),
           "velocity": velocity, "power_w": power, "armed": armed,
           "wind": np.tile(wind, (len(t), 1))}
    if terrain is not None:
        home = float(terrain.ground(np.asarray(spec.depot, float)))
        height = terrain.ground(np.array(xy)) + terrain.agl_m - home
        start = 11  # the first sample in the air (after 10 s on the ground)
        ramp = np.arange(1, vertical + 1) / vertical
        height[:start] = 0.0
        height[start:start + vertical] = ramp * height[start + vertical]
        height[landing:landing + vertical] = ramp[::-1] * height[landing - 1]
        height[landing + vertical:] = 0.0
        climb_rate = np.maximum(np.gradient(height, np.array(t)), 0.0)
        out["power_w"] = power + np.where(armed, frame.mass_kg * 9.80665 * climb_rate
                                          / frame.efficiency, 0.0)
        out["altitude"] = height
    return out
