"""Talking to the real angle-gateway over CAN, for the end-to-end tests (run inside scripts/vcan-run).

Contract (what the tests may rely on):
  * Dbc reads dbc/angle_gateway.dbc with canmatrix (Debian's python3-canmatrix), independent of
    the project's own codec: ids, cycle times, E2E data ids, decode to physical values and
    choice names, encode from physical values or choice names (rounded to the raw step).
  * crc_calculate_crc8() / p11_crc() / P11Checker are AUTOSAR's Crc_CalculateCRC8 and E2E
    Profile 11 (CRC chained from start value 0xFF with IsFirstCall = FALSE, then XORed with 0xFF
    (the profile's final XOR; the PRS examples: data ID 0x123, zero data → 0xCC), check states OK,
    OKSOMELOST, REPEATED, WRONGSEQUENCE, ERROR, NONEWDATA), written from the AUTOSAR
    description; p11_config() reads a receiver's configuration from the DBC with canmatrix.
  * Gateway writes a TOML config (plus a 0600 key file) into the test's log dir, starts the real
    angle-gateway binary the way the deployed unit runs it (the [process] real-time settings of
    gateway/deploy/angle-gateway.toml), waits for its first AngleData frame, stops it, and reads
    the timing record (one row per AngleData frame: the sample it carries, the frame's deadline,
    its tick's due and wake-up times, its send time).
  * ReferenceSender runs a bare periodic sender in the same guest beside the gateway and keeps
    every wake-up: the guest's scheduling latency in the same run. TimingAudit attributes each
    frame's time (deadline → tick due → wake → send → receive) and checks the part the gateway
    owns; a late wake-up or a long gap counts against the gateway only as far as the reference
    was on time then.
  * CalClient sends CalCommand frames with python-can (or cansend) and returns the one
    CalResponse echoing the command (unasked CALIBRATION_PROGRESS/RESULT frames are kept apart).
  * scenario_file() writes every scenario the tests give the sim source or `angle-calib
    simulate` (the test rate, the motion dict that MotionTruth also reads).
  * Truth holds a samples CSV written by `angle-calib simulate` with its truth columns; the same
    scenario drives the gateway's sim source, so row n is the truth of the gateway's sample n.
  * align_angles() pairs received AngleData frames with their timing records, finds the
    gateway's (unknown) sample epoch and angle zero robustly, and returns the residuals.
Only the standard library, python-can and canmatrix (run with /usr/bin/python3).
"""

from __future__ import annotations

import bisect
import contextlib
import csv
import dataclasses
import decimal
import hashlib
import hmac
import io
import logging
import math
import mmap
import os
import re
import signal
import statistics
import struct
import subprocess
import time
import tomllib
from pathlib import Path
from typing import Callable, Iterable, Sequence

import can

import vcan_harness as h

logging.getLogger("canmatrix").setLevel(logging.ERROR)
with contextlib.redirect_stdout(io.StringIO()):  # canmatrix prints "ldf is not supported"
    import canmatrix.formats

REPO = h.REPO
DBC_PATH = REPO / "dbc" / "angle_gateway.dbc"


def build_dir() -> Path:
    d = os.environ.get("AGW_BINARY_DIR")
    if not d:
        raise AssertionError("AGW_BINARY_DIR is not set: run through CTest (the build dir)")
    return Path(d)


def build_tool(rel: str, target: str) -> Path:
    """A program of the build tree; AssertionError naming the CMake target when it is missing."""
    p = build_dir() / rel
    if not (p.is_file() and os.access(p, os.X_OK)):
        raise AssertionError(f"{p} missing: build the CMake target '{target}' first")
    return p


def gateway_binary() -> Path:
    return build_tool("gateway/app/angle-gateway", "angle-gateway")


def dbc_tool() -> Path:
    return build_tool("protocol/tools/dbc-tool", "dbc-tool")


def angle_calib() -> Path:
    return build_tool("calib/tools/angle-calib", "angle-calib")


# --------------------------------------------------------------------------------------------
# The DBC through canmatrix


class Dbc:
    """dbc/angle_gateway.dbc as canmatrix reads it."""

    def __init__(self, path: Path = DBC_PATH):
        with contextlib.redirect_stdout(io.StringIO()):
            self.db = canmatrix.formats.loadp_flat(str(path))
        self.path = Path(path)
        self._by_id = {f.arbitration_id.id: f for f in self.db.frames}

    def frame(self, name: str):
        f = self.db.frame_by_name(name)
        if f is None:
            raise AssertionError(f"{self.path}: no message {name}")
        return f

    def id(self, name: str) -> int:
        return self.frame(name).arbitration_id.id

    def cycle_s(self, name: str) -> float:
        """GenMsgCycleTime in seconds."""
        ms = self.frame(name).cycle_time
        if not ms:
            raise AssertionError(f"{self.path}: {name} has no GenMsgCycleTime")
        return ms / 1000.0

    def data_id(self, name: str) -> int:
        return int(self.frame(name).attribute("E2EDataId", self.db))

    def choices(self, message: str, signal_name: str) -> dict[int, str]:
        return dict(self.frame(message).signal_by_name(signal_name).values)

    def choice_value(self, message: str, signal_name: str, choice: str) -> int:
        for k, v in self.choices(message, signal_name).items():
            if v == choice:
                return int(k)
        raise AssertionError(f"{message}.{signal_name} has no value '{choice}'")

    def decode(self, can_id: int, data: bytes) -> dict[str, float]:
        """Physical values of every signal present (multiplexed ones by the mux value).
        Integers stay int (raw × factor when the factor is integral), floats are float."""
        f = self._by_id.get(can_id)
        if f is None:
            raise AssertionError(f"id 0x{can_id:X} is not in {self.path.name}")
        out = {}
        for name, d in f.decode(bytes(data)).items():
            if d.signal.is_float:
                out[name] = float(d.raw_value)
            elif d.signal.factor == 1 and d.signal.offset == 0:
                out[name] = int(d.raw_value)
            else:
                out[name] = float(decimal.Decimal(d.raw_value) * d.signal.factor + d.signal.offset)
        return out

    def decode_named(self, can_id: int, data: bytes) -> dict[str, object]:
        """Like decode(), but signals with a value table give the choice name when it has one."""
        f = self._by_id[can_id]
        values = self.decode(can_id, data)
        for name in list(values):
            table = f.signal_by_name(name).values
            if table and isinstance(values[name], int) and values[name] in table:
                values[name] = table[values[name]]
        return values

    def raw_of(self, message: str, signal_name: str, value) -> int | float:
        """Raw value for a physical value (rounded to the nearest step) or a choice name."""
        s = self.frame(message).signal_by_name(signal_name)
        if s is None:
            raise AssertionError(f"{message} has no signal {signal_name}")
        if isinstance(value, str):
            return self.choice_value(message, signal_name, value)
        if s.is_float:
            return float(value)
        raw = (decimal.Decimal(str(value)) - s.offset) / s.factor
        return int(raw.to_integral_value(rounding=decimal.ROUND_HALF_EVEN))

    def encode(self, message: str, **values) -> bytes:
        """Encode with canmatrix from physical values / choice names (raw=… passes raw ints)."""
        raw = {k: self.raw_of(message, k, v) for k, v in values.items()}
        f = self.frame(message)
        return bytes(f.encode(raw))[: f.size]


_DBC: Dbc | None = None


def dbc() -> Dbc:
    global _DBC
    if _DBC is None:
        _DBC = Dbc()
    return _DBC


# --------------------------------------------------------------------------------------------
# E2E: AUTOSAR E2E Profile 11, written here from the AUTOSAR E2E library's description (not by
# calling the project's C++)


def crc_calculate_crc8(data: bytes, start_value: int = 0xFF, is_first_call: bool = True) -> int:
    """AUTOSAR Crc_CalculateCRC8: CRC-8 SAE J1850 (poly 0x1D, MSB first), initial value 0xFF, final
    XOR 0xFF. Not the first call: start_value is the previous call's result, so the register
    starts at start_value ^ 0xFF. ("123456789", first call → 0x4B.)"""
    crc = 0xFF if is_first_call else (start_value ^ 0xFF)
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1D) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc ^ 0xFF


@dataclasses.dataclass(frozen=True)
class P11Config:
    """E2E_P11ConfigType (offsets and length in bits, as AUTOSAR counts them)."""
    data_id: int
    data_id_mode: str = "BOTH"  # or "NIBBLE"
    data_length: int = 64
    crc_offset: int = 0
    counter_offset: int = 8
    data_id_nibble_offset: int = 12
    max_delta_counter: int = 1


def p11_crc(cfg: P11Config, data: bytes) -> int:
    """The E2E P11 CRC: Crc_CalculateCRC8 over the data-ID low byte, then the high byte (BOTH) or
    0x00 (NIBBLE), then the data before and after the CRC byte — every call with IsFirstCall =
    FALSE, the first with start value 0xFF — and the result XORed with 0xFF (Profile 11's final
    XOR, which makes it Profile 1's CRC: register from 0x00, no xor-out)."""
    high = 0 if cfg.data_id_mode == "NIBBLE" else (cfg.data_id >> 8) & 0xFF
    crc = crc_calculate_crc8(bytes([cfg.data_id & 0xFF]), 0xFF, False)
    crc = crc_calculate_crc8(bytes([high]), crc, False)
    k, n = cfg.crc_offset // 8, cfg.data_length // 8
    if k > 0:
        crc = crc_calculate_crc8(bytes(data[:k]), crc, False)
    if k + 1 < n:
        crc = crc_calculate_crc8(bytes(data[k + 1:n]), crc, False)
    return crc ^ 0xFF


def _nibble(data: bytes, offset: int) -> int:
    return (data[offset // 8] >> (offset % 8)) & 0x0F


P11_STATES = ("OK", "OKSOMELOST", "REPEATED", "WRONGSEQUENCE", "ERROR", "NONEWDATA")


class P11Checker:
    """E2E_P11Check with its state, starting as E2E_P11CheckInit leaves it (Counter 0x0E)."""

    def __init__(self, cfg: P11Config):
        self.cfg = cfg
        self.counter = 14
        self.counts = {s: 0 for s in P11_STATES}
        self.errors: list[str] = []  # hex of the frames in ERROR (the first 10)

    def check(self, data: bytes | None) -> str:
        """The status of one receive cycle: `data` the frame's payload, None for no new data."""
        cfg = self.cfg
        if data is None:
            status = "NONEWDATA"
        elif len(data) != cfg.data_length // 8:
            status = "ERROR"
        else:
            received = _nibble(data, cfg.counter_offset)
            valid = data[cfg.crc_offset // 8] == p11_crc(cfg, data)
            if cfg.data_id_mode == "NIBBLE":
                valid = valid and _nibble(data, cfg.data_id_nibble_offset) == (cfg.data_id >> 8) & 0x0F
            if not valid or received > 14:  # 15 is never sent (the counter runs 0..14)
                status = "ERROR"
            else:
                delta = received - self.counter if received >= self.counter else 15 + received - self.counter
                if delta > cfg.max_delta_counter:
                    status = "WRONGSEQUENCE"
                elif delta > 1:
                    status = "OKSOMELOST"
                elif delta == 1:
                    status = "OK"
                else:
                    status = "REPEATED"
                self.counter = received
        self.counts[status] += 1
        if status == "ERROR" and len(self.errors) < 10:
            self.errors.append(bytes(data).hex().upper())
        return status


def p11_config(name: str, db: Dbc | None = None) -> P11Config | None:
    """The P11 configuration a receiver takes from the DBC (canmatrix): E2EProfile P11, E2EDataId,
    E2EDataIdMode, E2EMaxDeltaCounter, the Crc / AliveCounter / DataIdNibble signals; None when
    the message is not E2E protected."""
    db = db or dbc()
    f = db.frame(name)
    if str(f.attribute("E2EProfile", db.db)) != "P11":
        return None
    mode = str(f.attribute("E2EDataIdMode", db.db) or "BOTH")

    def lsb(signal_name: str) -> int:
        s = f.signal_by_name(signal_name)
        if s is None or not s.is_little_endian:
            raise AssertionError(f"{name}: no Intel signal {signal_name} for E2E P11")
        return s.start_bit

    return P11Config(data_id=int(f.attribute("E2EDataId", db.db)), data_id_mode=mode,
                     data_length=8 * f.size, crc_offset=lsb("Crc"),
                     counter_offset=lsb("AliveCounter"),
                     data_id_nibble_offset=lsb("DataIdNibble") if mode == "NIBBLE" else 12,
                     max_delta_counter=int(f.attribute("E2EMaxDeltaCounter", db.db) or 1))


def p11_check_stream(msgs: Iterable[can.Message], db: Dbc | None = None) -> dict[str, P11Checker]:
    """Every frame of an E2E-protected message through its own P11Checker, in arrival order."""
    db = db or dbc()
    checkers: dict[int, tuple[str, P11Checker]] = {}
    for f in db.db.frames:
        cfg = p11_config(f.name, db)
        if cfg is not None:
            checkers[f.arbitration_id.id] = (f.name, P11Checker(cfg))
    for m in msgs:
        if not m.is_extended_id and not m.is_remote_frame and m.arbitration_id in checkers:
            checkers[m.arbitration_id][1].check(bytes(m.data))
    return {name: checker for name, checker in checkers.values()}


# --------------------------------------------------------------------------------------------
# Configuration and the daemon


def toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    s = str(v).replace("\\", "\\\\").replace('"', '\\"')
    return f'"{s}"'


def toml_text(sections: dict[str, dict]) -> str:
    out = []
    for name, keys in sections.items():
        out.append(f"[{name}]")
        out.extend(f"{k} = {toml_value(v)}" for k, v in keys.items())
        out.append("")
    return "\n".join(out)


# Sensor sample rate of the tests' sim scenarios (the built-in ones run at 10 kHz). In a UML
# guest every syscall costs 50–250 µs (ptrace), so anything the gateway does per sample that
# enters the kernel (a clock read) costs ~1 % of the vCPU per kHz; 2 kHz keeps the guest's one
# vCPU free enough for the timing checks, and is plenty for every check (hall_mismatch_samples
# = 4 → 2 ms, stuck 50 ms, ≤ 0.9° per sample at 1800 °/s). scripts/bench-vcan measures 10 kHz.
TEST_SAMPLE_RATE_HZ = 2000.0


def scenario_toml(scenario: dict) -> str:
    """A scenario TOML (calib/io/DESIGN.md) from a dict: scalars at the top, tables as dicts
    ("magnet", "bridge", "motion", …), arrays of tables as lists of dicts ("motion.segments",
    "faults")."""
    top, tables, arrays = [], [], []
    for k, v in scenario.items():
        if k == "motion":
            segs = v.get("segments", [])
            tables.append(("motion", {kk: vv for kk, vv in v.items() if kk != "segments"}))
            arrays.append(("motion.segments", segs))
        elif isinstance(v, dict):
            tables.append((k, v))
        elif isinstance(v, list):
            arrays.append((k, v))
        else:
            top.append(f"{k} = {toml_value(v)}")
    out = top + [""]
    for name, keys in tables:
        out += [f"[{name}]"] + [f"{k} = {toml_value(v)}" for k, v in keys.items()] + [""]
    for name, items in arrays:
        for item in items:
            out += [f"[[{name}]]"] + [f"{k} = {toml_value(v)}" for k, v in item.items()] + [""]
    return "\n".join(out)


# A calibration drive: a hold, then 360 °/s for as long as a test runs (what the calibrations by
# constant speed need; the hold identifies the sample epoch).
CAL_MOTION = {"start_deg": 0.0, "repeat": False, "segments": [
    {"type": "hold", "duration_s": 0.5},
    {"type": "constant", "duration_s": 600.0, "speed_dps": 360.0},
]}


def scenario_file(log_dir: Path, name: str, motion: dict | None = None, *,
                  base: str = "app-note", sample_rate_hz: float | None = TEST_SAMPLE_RATE_HZ,
                  extra: dict | None = None) -> Path:
    """Writes <log_dir>/<name>.scenario.toml for the sim source and `angle-calib simulate`: a
    built-in scenario (`base`: "app-note", the app note's sensor; "demo" (counter; turns,
    sweeps, stairs, repeated)) with the test's motion plan (MotionTruth reads the same
    dict), sampled at the test rate (None: the base's own rate, 10 kHz), and `extra` tables or
    arrays of tables ("magnet", "bridge", "faults", …) over it."""
    scenario: dict = {"base": base, "name": name}
    if motion is not None:
        scenario["motion"] = motion
    if sample_rate_hz is not None:
        scenario["sample_rate_hz"] = sample_rate_hz
    scenario.update(extra or {})
    p = Path(log_dir) / f"{name}.scenario.toml"
    p.write_text(scenario_toml(scenario))
    return p


DEMO_KEY_HEX = (REPO / "gateway" / "deploy" / "demo.key").read_text().strip()


def write_key_file(path: Path, key_hex: str = DEMO_KEY_HEX) -> bytes:
    """A key file the gateway accepts (mode 0600); returns the secret's bytes."""
    path = Path(path)
    if path.exists():
        path.unlink()
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "w") as f:
        f.write(key_hex + "\n")
    return bytes.fromhex(key_hex)


@dataclasses.dataclass(frozen=True)
class TimingRecord:
    """One row of the gateway's timing record (gateway/pipeline/frame_timing.hpp)."""
    sequence: int
    alive: int
    result: int  # 0 = sent
    sample_mono_ns: int  # 0 = the frame carried no sample
    send_mono_ns: int
    send_real_ns: int
    sample_t_s: float | None = None  # the sample's source time (t_s), when the record has it
    deadline_mono_ns: int = 0  # the frame's slot on its grid
    tick_due_mono_ns: int = 0  # deadline of the timer tick that sent it
    wake_mono_ns: int = 0  # the wake-up for that tick
    skipped: int = 0  # older deadlines this (late) frame skipped

    def real(self, mono_ns: int) -> float:
        """A CLOCK_MONOTONIC time of this record on CLOCK_REALTIME, in seconds."""
        return (mono_ns + self.send_real_ns - self.send_mono_ns) / 1e9


def read_timing(path: Path) -> list[TimingRecord]:
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return [TimingRecord(int(r["sequence"]), int(r["alive"]), int(r["result"]),
                         int(r["sample_mono_ns"]), int(r["send_mono_ns"]), int(r["send_real_ns"]),
                         float(r["sample_t_s"]) if r.get("sample_t_s") not in (None, "") else None,
                         int(r.get("deadline_mono_ns") or 0), int(r.get("tick_due_mono_ns") or 0),
                         int(r.get("wake_mono_ns") or 0), int(r.get("skipped") or 0))
            for r in rows]


# The gateway runs in the tests as the deployed unit runs it: the [process] real-time settings
# of the example deployment (SCHED_FIFO priority, mlockall; realtime_required stays off, so a
# guest or host that does not permit them gets a warning in the log and the normal policy).
# AGW_VCAN_REALTIME=0 runs the tests without them (to compare the figures).
DEPLOYED_PROCESS = {k: v for k, v in tomllib.loads(
    (REPO / "gateway" / "deploy" / "angle-gateway.toml").read_text())["process"].items()
    if k in ("sched_priority", "lock_memory")}
REALTIME = os.environ.get("AGW_VCAN_REALTIME", "1") != "0"


def process_settings(realtime: bool | None = None) -> dict:
    """The [process] keys the tests give the gateway."""
    return dict(DEPLOYED_PROCESS) if (REALTIME if realtime is None else realtime) else {
        "sched_priority": 0, "lock_memory": False}


class Gateway:
    """One angle-gateway process on vcan0 with a config written into `log_dir`.

    settings: extra TOML sections/keys, merged over the test defaults (sim source, seed/key with
    the demo key, store <log_dir>/<name>.calibration.json, plain log, timing record)."""

    def __init__(self, log_dir: Path, name: str = "gateway", settings: dict | None = None,
                 store: Path | None = None, secure: bool = True, timing: bool = True,
                 iface: str = "vcan0", extra_args: Sequence[str] = (),
                 env: dict[str, str] | None = None, wrapper: Sequence[str] = ()):
        self.log_dir = Path(log_dir)
        self.name = name
        self.key_path = self.log_dir / f"{name}.key"
        self.secret = write_key_file(self.key_path)
        self.store = Path(store) if store else self.log_dir / f"{name}.calibration.json"
        self.timing_path = self.log_dir / f"{name}.timing.csv" if timing else None
        if self.timing_path and self.timing_path.exists():
            self.timing_path.unlink()
        sections: dict[str, dict] = {
            "can": {"interface": iface},
            "dbc": {"path": str(DBC_PATH)},
            "source": {"kind": "sim"},
            # A stalled guest must not shift simulated time (the truth alignment relies on
            # sample time = epoch + t_s); bursts of old samples are fine for the checks.
            "sim": {"scenario": "app-note", "max_lag_ms": 60000},
            "store": {"path": str(self.store)},
            "security": {"enabled": secure, "key_file": str(self.key_path)},
            "log": {"format": "plain", "level": "info"},
            "process": process_settings(),
        }
        if self.timing_path:
            sections["timing"] = {"record_file": str(self.timing_path)}
        for sec, keys in (settings or {}).items():
            sections.setdefault(sec, {}).update(keys)
        self.config_path = self.log_dir / f"{name}.toml"
        self.config_path.write_text(toml_text(sections))
        # wrapper: a command the gateway runs under (strace …); pid is then the gateway's own.
        self.proc = h.Process([*wrapper, str(gateway_binary()), "--config", str(self.config_path),
                               *extra_args], self.log_dir, name=name, env=env)
        self._pid = self.proc.pid
        if wrapper:
            h.wait_until(lambda: self._child() or not self.proc.alive(), 30, "the wrapped gateway")
            self._pid = self._child() or self.proc.pid
        self.started_mono = time.monotonic()
        self.started_real = time.time()

    def _child(self) -> int:
        try:
            kids = Path(f"/proc/{self.proc.pid}/task/{self.proc.pid}/children").read_text().split()
        except OSError:
            return 0
        return int(kids[0]) if kids else 0

    @property
    def pid(self) -> int:
        return self._pid

    def alive(self) -> bool:
        return self.proc.alive()

    def log(self) -> str:
        return self.proc.errors()

    def wait_first_frame(self, rx: h.FrameCollector, since: int = 0,
                         timeout: float = 30.0) -> can.Message:
        """The first AngleData frame received at or after index `since` (started the
        collector before the gateway to get every frame); fails with the log if the gateway
        exits or is silent."""
        angle_id = dbc().id("AngleData")
        deadline = time.monotonic() + timeout
        while True:
            got = rx.messages(lambda m: m.arbitration_id == angle_id, since)
            if got:
                return got[0]
            if not self.alive():
                raise AssertionError(f"{self.name} exited with {self.proc.popen.returncode} "
                                     f"before sending AngleData:\n{self.log()}")
            if time.monotonic() > deadline:
                raise AssertionError(f"{self.name}: no AngleData within {timeout} s:\n{self.log()}")
            time.sleep(0.02)

    def stop(self, sig: int = signal.SIGTERM, timeout: float = 10.0) -> tuple[int, float]:
        if self._pid != self.proc.pid and self.alive():  # wrapped: signal the gateway itself
            t0 = time.monotonic()
            with contextlib.suppress(ProcessLookupError):
                os.kill(self._pid, sig)
            return self.proc.wait(timeout), time.monotonic() - t0
        return self.proc.stop(sig, timeout)

    def work(self) -> dict[str, int] | None:
        """The daemon's own count of its hot path's system calls (the 'work:' line at exit)."""
        m = re.search(r"work: (\d+) ticks, (\d+) AngleData and (\d+) Diagnostics frames, (\d+) "
                      r"wake-ups; (\d+) system calls", self.log())
        return dict(zip(("ticks", "angle_frames", "diagnostics_frames", "wakeups", "syscalls"),
                        map(int, m.groups()))) if m else None

    def kill(self) -> None:
        if self.alive():
            self.proc.popen.kill()
        self.proc.popen.wait()

    def records(self) -> list[TimingRecord]:
        if not self.timing_path or not self.timing_path.exists():
            raise AssertionError(f"{self.name}: no timing record at {self.timing_path}:\n{self.log()}")
        return read_timing(self.timing_path)

    def own_stop_latency_ms(self) -> float | None:
        """The daemon's own 'stopped (exit status N), X ms after the stop request' figure."""
        m = re.search(r"stopped \(exit status \d+\), ([0-9.]+) ms after the stop request", self.log())
        return float(m.group(1)) if m else None

    def close(self) -> None:
        self.proc.close()

    def __enter__(self) -> "Gateway":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


# --------------------------------------------------------------------------------------------
# Commands


@dataclasses.dataclass
class Response:
    msg: can.Message
    values: dict  # signal → physical value (int/float)
    named: dict  # signal → choice name where the value table has one

    @property
    def command(self) -> int:
        return int(self.values["Command"])

    @property
    def result(self) -> str:
        return str(self.named["Result"])

    @property
    def cal_state(self) -> str:
        return str(self.named["CalState"])

    @property
    def security_state(self) -> str:
        return str(self.named["SecurityState"])

    @property
    def parameter(self) -> int | float:
        """READ_PARAMETER: ParameterInteger or ParameterValue, whichever the index selects."""
        return self.values["ParameterInteger"] if "ParameterInteger" in self.values else self.values["ParameterValue"]

    def __getitem__(self, key):
        return self.values[key]

    def __repr__(self) -> str:
        return f"CalResponse({bytes(self.msg.data).hex().upper()}: {self.named})"


UNASKED = (240, 241)  # CALIBRATION_PROGRESS, CALIBRATION_RESULT
COMMAND_CODES = range(1, 13)  # START_CALIBRATION .. SEND_KEY
INVALID_COMMAND = 0  # the answer to a frame whose byte 0 is no command code


def answer_of(code: int) -> tuple[int, int | None]:
    """(Command, RejectedCommand) of the answer to a frame with byte 0 `code`: the code itself for
    a command, else INVALID_COMMAND with the code in RejectedCommand (byte 3)."""
    return (code, None) if code in COMMAND_CODES else (INVALID_COMMAND, code)

# How long the client waits to see a response: not a bound on the gateway (it answers within a
# few ms by the frames' kernel stamps) but on this observer, which a busy host runs seconds late.
RESPONSE_WAIT_S = h.OBSERVER_WAIT_S


class CalClient:
    """CalCommand → CalResponse over vcan0 with python-can (the FrameCollector's socket)."""

    def __init__(self, rx: h.FrameCollector, secret: bytes | None = None):
        self.rx = rx
        self.db = dbc()
        self.cmd_id = self.db.id("CalCommand")
        self.rsp_id = self.db.id("CalResponse")
        self.secret = secret

    def response_of(self, m: can.Message) -> Response:
        return Response(m, self.db.decode(m.arbitration_id, m.data),
                        self.db.decode_named(m.arbitration_id, m.data))

    def responses(self, since: int = 0, unasked: bool | None = None) -> list[Response]:
        """CalResponse frames since index `since` (unasked: only 240/241, False: only echoes)."""
        out = []
        for m in self.rx.messages(lambda m: m.arbitration_id == self.rsp_id, since):
            r = self.response_of(m)
            if unasked is None or (r.command in UNASKED) == unasked:
                out.append(r)
        return out

    def send_data(self, data: bytes, code: int | None, timeout: float = RESPONSE_WAIT_S,
                  with_cansend: bool = False) -> Response:
        """Send raw CalCommand bytes (any length 0..8) and return the response answering `code`
        (byte 0, or 0 for an empty frame when code is None; see answer_of)."""
        mark = self.rx.mark()
        if with_cansend:
            h.cansend(self.rx.iface, f"{self.cmd_id:03X}#{bytes(data).hex().upper()}")
        else:
            self.rx.send(self.cmd_id, bytes(data))
        want, rejected = answer_of((data[0] if data else 0) if code is None else code)
        # The Command value alone tells an answer from another: no unasked frame (240/241) and no
        # answer to another code can match.
        m = self.rx.wait_for(
            lambda m: m.arbitration_id == self.rsp_id and len(m.data) == 8 and m.data[0] == want
            and (rejected is None or m.data[3] == rejected),
            timeout=timeout, since=mark, what=f"CalResponse answering command {code}")
        return self.response_of(m)

    def command(self, command: str, timeout: float = RESPONSE_WAIT_S, with_cansend: bool = False,
                **args) -> Response:
        """Encode CalCommand (canmatrix) from a command name and physical/choice arguments."""
        data = self.db.encode("CalCommand", Command=command, **args)
        return self.send_data(data, data[0], timeout, with_cansend)

    def key_for(self, seed: int, secret: bytes | None = None) -> int:
        seed_bytes = seed.to_bytes(4, "big")  # as in the frame (bytes 3..6, big-endian)
        digest = hmac.new(secret if secret is not None else self.secret, seed_bytes,
                          hashlib.sha256).digest()
        return int.from_bytes(digest[:4], "big")

    def unlock(self) -> Response:
        seed = self.command("REQUEST_SEED")
        assert seed.result == "ACK", f"REQUEST_SEED refused: {seed}"
        if seed["Seed"] == 0 and seed.security_state in ("UNLOCKED", "DISABLED"):
            return seed
        r = self.command("SEND_KEY", Key=self.key_for(int(seed["Seed"])))
        assert r.result == "ACK" and r.security_state == "UNLOCKED", f"unlock failed: {r}"
        return r

    def read_parameter(self, index) -> int | float:
        """The value: an int for the integer parameters (ParameterInteger), else a float."""
        r = self.command("READ_PARAMETER", ParameterIndex=index)
        assert r.result == "ACK", f"READ_PARAMETER {index}: {r}"
        return r.parameter


# --------------------------------------------------------------------------------------------
# Truth from the simulator and the alignment of frames with it


class MotionTruth:
    """The shaft of a scenario's motion plan, in closed form (a port of calib/sim/src/motion.cpp,
    checked against `angle-calib simulate` by the tests): sample n is at t = n / rate. Same
    interface as Truth (rows, rate, t(), shaft(), velocity(), max_acceleration())."""

    def __init__(self, motion: dict, rate: float = TEST_SAMPLE_RATE_HZ, rows: int = 10**9):
        self.rate = float(rate)
        self.rows = rows
        self.start = float(motion.get("start_deg", 0.0))
        self.repeat = bool(motion.get("repeat", False))
        self.pieces = []
        t, pos = 0.0, self.start
        for seg in motion["segments"]:
            d = self._duration(seg)
            piece = (seg, t, d, pos)
            self.pieces.append(piece)
            pos = self._evaluate(piece, d)[0]
            t += d
        self.end, self.duration = pos, t
        self.t0 = 0.0

    @staticmethod
    def _duration(seg: dict) -> float:
        kind = seg["type"]
        if kind in ("constant", "hold"):
            return float(seg.get("duration_s", 1.0))
        if kind == "sweep":
            return float(seg.get("period_s", 8.0)) * float(seg.get("cycles", 1.0))
        if kind == "stairs":
            return int(seg.get("steps", 12)) * (float(seg.get("hold_s", 0.5)) + float(seg.get("move_s", 0.1)))
        raise AssertionError(f"MotionTruth: segment type {kind!r} not supported")

    @staticmethod
    def _evaluate(piece, u: float) -> tuple[float, float]:
        seg, _, _, p0 = piece
        kind = seg["type"]
        if kind == "constant":
            v = float(seg.get("speed_dps", 360.0))
            return p0 + v * u, v
        if kind == "hold":
            return p0, 0.0
        if kind == "sweep":
            a, per = float(seg.get("amplitude_deg", 1080.0)), float(seg.get("period_s", 8.0))
            if seg.get("shape", "sine") == "sine":
                w = 2 * math.pi / per
                return p0 + a * math.sin(w * u), a * w * math.cos(w * u)
            x = u / per - math.floor(u / per)
            v = 4.0 * a / per
            if x < 0.25:
                return p0 + v * per * x, v
            if x < 0.75:
                return p0 + v * per * (0.5 - x), -v
            return p0 + v * per * (x - 1.0), v
        if kind == "stairs":
            steps, step = int(seg.get("steps", 12)), float(seg.get("step_deg", 30.0))
            hold, move = float(seg.get("hold_s", 0.5)), float(seg.get("move_s", 0.1))
            cycle = hold + move
            k = int(math.floor(u / cycle))
            if k >= steps:
                return p0 + steps * step, 0.0
            r = u - k * cycle
            base = p0 + k * step
            if r < move:
                x = r / move
                return (base + step * 0.5 * (1.0 - math.cos(math.pi * x)),
                        step * 0.5 * math.pi / move * math.sin(math.pi * x))
            return base + step, 0.0
        raise AssertionError(kind)

    def _within_pass(self, t: float) -> tuple[float, float]:
        starts = [p[1] for p in self.pieces]
        i = max(0, bisect.bisect_right(starts, t) - 1)
        piece = self.pieces[i]
        return self._evaluate(piece, min(max(t - piece[1], 0.0), piece[2]))

    def state(self, t: float) -> tuple[float, float]:
        if not self.pieces:
            return self.start, 0.0
        if not t > 0.0:
            t = 0.0
        if t < self.duration:
            return self._within_pass(t)
        if not self.repeat:
            return self.end, 0.0
        n = math.floor(t / self.duration)
        pos, vel = self._within_pass(t - n * self.duration)
        return pos + n * (self.end - self.start), vel

    def t(self, i: int) -> float:
        return i / self.rate

    def shaft(self, i: int) -> float:
        return self.state(i / self.rate)[0]

    def velocity(self, i: int) -> float:
        return self.state(i / self.rate)[1]

    def max_acceleration(self, i: int, before_s: float, after_s: float = 0.0) -> float:
        step = max(1, int(round(self.rate * 1e-3)))
        a, b = max(0, i - int(before_s * self.rate)), i + int(after_s * self.rate)
        worst = 0.0
        for j in range(a, b - step + 1, step):
            worst = max(worst, abs(self.velocity(j + step) - self.velocity(j)) * self.rate / step)
        return worst


def simulate(scenario: str | Path, out_csv: Path, seed: int | None = None) -> Path:
    """`angle-calib simulate` with its truth columns (shaft_deg, field_deg,
    shaft_velocity_dps, faults)."""
    argv = [str(angle_calib()), "simulate", "--scenario", str(scenario), "--out", str(out_csv)]
    if seed is not None:
        argv += ["--seed", str(seed)]
    h.run(argv, timeout=300)
    return Path(out_csv)


class Truth:
    """The truth columns of a samples CSV (angle-calib simulate): row n at t_s[n]. Rows are
    parsed on first use (a guest parses ~40 000 rows/s; a test needs about a thousand)."""

    def __init__(self, path: Path):
        self.path = Path(path)
        text = self.path.read_text()
        self._lines = text.split("\n")
        header = self._lines[0].strip().split(",")
        col = {n: i for i, n in enumerate(header)}
        for need in ("t_s", "shaft_deg", "shaft_velocity_dps"):
            if need not in col:
                raise AssertionError(f"{path}: no column {need} (simulate with truth)")
        self._cols = (col["t_s"], col["shaft_deg"], col["shaft_velocity_dps"], col.get("faults"))
        while self._lines and not self._lines[-1].strip():
            self._lines.pop()
        self.rows = len(self._lines) - 1
        if self.rows < 2:
            raise AssertionError(f"{path}: fewer than two samples")
        self._cache: dict[int, tuple[float, float, float, int]] = {}
        self.t0 = self.row(0)[0]
        self.rate = (self.rows - 1) / (self.row(self.rows - 1)[0] - self.t0)

    def row(self, i: int) -> tuple[float, float, float, int]:
        """(t_s, shaft_deg, shaft_velocity_dps, faults) of row i."""
        r = self._cache.get(i)
        if r is None:
            f = self._lines[i + 1].split(",")
            it, ish, iv, ifa = self._cols
            r = (float(f[it]), float(f[ish]), float(f[iv]), int(float(f[ifa])) if ifa is not None else 0)
            self._cache[i] = r
        return r

    def t(self, i: int) -> float:
        return self.row(i)[0]

    def shaft(self, i: int) -> float:
        return self.row(i)[1]

    def velocity(self, i: int) -> float:
        return self.row(i)[2]

    def max_acceleration(self, i: int, before_s: float, after_s: float = 0.0) -> float:
        """max |d velocity / dt| over [t_i − before_s, t_i + after_s] (1 ms differences)."""
        step = max(1, int(round(self.rate * 1e-3)))
        a = max(0, i - int(before_s * self.rate))
        b = min(self.rows - 1, i + int(after_s * self.rate))
        worst = 0.0
        for j in range(a, b - step + 1, step):
            dv = self.velocity(j + step) - self.velocity(j)
            worst = max(worst, abs(dv) * self.rate / step)
        return worst


def wrap180(x: float) -> float:
    return math.remainder(x, 360.0)


def circular_mean_deg(xs: Iterable[float]) -> float:
    s = c = 0.0
    for x in xs:
        s += math.sin(math.radians(x))
        c += math.cos(math.radians(x))
    return math.degrees(math.atan2(s, c))


def circular_median_deg(xs: Sequence[float]) -> float:
    c0 = circular_mean_deg(xs)
    return wrap180(statistics.median(wrap180(x - c0) for x in xs) + c0)


def rms(values: Sequence[float]) -> float:
    return math.sqrt(statistics.fmean(x * x for x in values)) if values else float("nan")


@dataclasses.dataclass
class AngleFrame:
    """One received AngleData frame, decoded with canmatrix, and its timing record."""
    rx_ts: float
    alive: int
    status: str
    angle: float | None  # None = SNA
    turns: int
    velocity: float
    security_disabled: int
    record: TimingRecord | None = None


def decode_angle_frames(messages: Sequence[can.Message]) -> list[AngleFrame]:
    db = dbc()
    status_names = db.choices("AngleData", "Status")
    out = []
    for m in messages:
        v = db.decode(m.arbitration_id, m.data)
        raw_angle = int(round(v["Angle"] / 0.01))
        out.append(AngleFrame(rx_ts=m.timestamp, alive=int(v["AliveCounter"]),
                              status=status_names.get(int(v["Status"]), str(v["Status"])),
                              angle=None if raw_angle == 65535 else float(v["Angle"]),
                              turns=int(v["Turns"]), velocity=float(v["Velocity"]),
                              security_disabled=int(v["SecurityDisabled"])))
    return out


def pair_with_records(frames: list[AngleFrame], records: Sequence[TimingRecord],
                      max_latency_s: float = 2.0, clock_error_s: float = 0.05) -> int:
    """Attach to each frame its timing record, in order: one CAN_RAW socket receives the frames
    in the order they were sent, so each frame takes the first sent record after the previous
    frame's record with the same alive counter and a send time (CLOCK_REALTIME, same guest clock)
    in [receive − max_latency_s, receive + clock_error_s]. The upper margin covers the record's
    clock (the calibrated cycle counter, off by up to about a millisecond after a long stall of
    the guest) and stays far below the alive counter's repeat (15 frames), so a frame is never
    given the record of the frame sent 15 periods before or after it. Returns how many frames
    got one (frames of other runs or without a record get None)."""
    sent = [r for r in records if r.result == 0]
    times = [r.send_real_ns / 1e9 for r in sent]
    paired, j = 0, 0
    for f in frames:
        f.record = None
        k = max(j, bisect.bisect_left(times, f.rx_ts - max_latency_s))
        while k < len(sent) and times[k] <= f.rx_ts + clock_error_s:
            if sent[k].alive == f.alive:
                f.record = sent[k]
                paired += 1
                j = k + 1
                break
            k += 1
    return paired


def truth_row(frame: AngleFrame, truth: Truth, epoch_ns: float | None, speed: float = 1.0) -> int | None:
    """The truth row of the sample a frame carries: from the record's own source time t_s when
    it has one (exact), else from a sample epoch (CLOCK_MONOTONIC ns of the first row):
    row = (sample_mono − epoch)·speed·rate."""
    if frame.record is None or frame.record.sample_mono_ns <= 0:
        return None
    if frame.record.sample_t_s is not None:
        i = int(round((frame.record.sample_t_s - truth.t0) * truth.rate))
    elif epoch_ns is None:
        return None
    else:
        i = int(round((frame.record.sample_mono_ns - epoch_ns) * 1e-9 * speed * truth.rate))
    return i if 0 <= i < truth.rows else None


EPOCH_COST_CAP_DEG = 20.0


def estimate_epoch(frames: Sequence[AngleFrame], truth: Truth, speed: float = 1.0,
                   search_s: float = 10.0) -> tuple[int, float]:
    """The gateway's sample epoch (CLOCK_MONOTONIC ns at which the source's first row was due),
    found robustly: the least mean of min(|angle − truth − zero|, 20°) (zero = circular median;
    the cap keeps outliers from deciding) over a
    coarse-to-fine search on the sample grid (10, 1, 0.1 ms at 10 kHz) within search_s before
    the first frame's sample. Needs motion that is not constant speed in the frames (a hold, a
    reversal), else time and zero are interchangeable. Returns (epoch_ns, its cost in deg)."""
    usable = [f for f in frames if f.angle is not None and f.record is not None
              and f.record.sample_mono_ns > 0]
    if len(usable) < 20:
        raise AssertionError(f"only {len(usable)} frames with a valid angle and a timing record")
    period_ns = 1e9 / truth.rate / speed
    x0 = min(f.record.sample_mono_ns for f in usable)
    subset = usable[:: max(1, len(usable) // 300)]

    def row(f, epoch):
        i = int(round((f.record.sample_mono_ns - epoch) * 1e-9 * speed * truth.rate))
        return i if 0 <= i < truth.rows else None

    def cost(epoch: float) -> float:
        res = []
        for f in subset:
            i = row(f, epoch)
            if i is not None:
                res.append(wrap180(f.angle - truth.shaft(i)))
        if len(res) < max(10, len(subset) // 2):
            return math.inf
        zero = circular_median_deg(res)
        # Truncated L1: robust to outliers (each costs at most CAP), yet a minority of frames
        # that disagree (a hold among constant-speed frames) still decides, unlike a median.
        return statistics.fmean(min(abs(wrap180(r - zero)), EPOCH_COST_CAP_DEG) for r in res)

    best_n, best_cost = 0, math.inf
    for grid, span in ((100, None), (10, 15), (1, 15)):
        if span is None:
            cands = range(0, int(search_s * truth.rate * speed) + 1, grid)
        else:
            cands = range(max(0, best_n - span * grid), best_n + span * grid + 1, grid)
        best_cost = math.inf
        for n in cands:
            c = cost(x0 - n * period_ns)
            if c < best_cost:
                best_cost, best_n = c, n
    epoch = int(round(x0 - best_n * period_ns))
    # Cross-check with the record's own source time, when it has one: the estimate must map every
    # frame's sample to its t_s within 2 samples (the estimate is good to about one sample:
    # adjacent samples differ by the noise level at the holds that pin it, and both sides round
    # to the sample grid; a larger difference means a wrong estimate or a pause of the gateway's
    # simulated time).
    off = [((f.record.sample_mono_ns - epoch) * 1e-9 * speed + truth.t0) - f.record.sample_t_s
           for f in usable if f.record.sample_t_s is not None]
    if off:
        worst = max(abs(x) for x in off)
        if worst > 2.0 / truth.rate:
            raise AssertionError(
                f"the estimated sample epoch disagrees with the records' sample_t_s by up to "
                f"{worst * 1e3:.3f} ms ({sum(1 for x in off if abs(x) > 0.5 / truth.rate)} of "
                f"{len(off)} frames; median {statistics.median(off) * 1e3:.3f} ms)")
    return epoch, best_cost


@dataclasses.dataclass
class Residuals:
    """Errors of a set of frames against the truth, for one epoch."""
    frames: list  # (AngleFrame, truth row)
    zero_deg: float  # gateway angle − shaft angle (circular median): the zero offset
    angle: list  # wrap(angle − shaft − zero), deg
    position: list  # 360·Turns + Angle − shaft − median of it, deg (no wrap: turns count)
    position_offset_deg: float
    velocity: list  # (Velocity − truth velocity, truth velocity, truth row)

    def describe(self, what: str = "angle error") -> str:
        r = [abs(x) for x in self.angle]
        return (f"{what}: {len(r)} frames, |e| p50 {h.percentile(r, 0.5):.3f}, p99 "
                f"{h.percentile(r, 0.99):.3f}, max {max(r):.3f} deg, RMS {rms(self.angle):.3f} deg; "
                f"zero {self.zero_deg:+.3f} deg")

    @property
    def peak(self) -> float:
        return max(abs(x) for x in self.angle)

    @property
    def p99(self) -> float:
        return h.percentile([abs(x) for x in self.angle], 0.99)


def residuals(frames: Sequence[AngleFrame], truth: Truth, epoch_ns: int, speed: float = 1.0,
              select: Callable[[AngleFrame, int], bool] | None = None, sign: float = 1.0,
              flip_deg: float = 0.0) -> Residuals:
    """Residuals of the frames with a valid angle (and select(frame, row) true). sign/flip_deg
    transform the gateway's angle first: the tests use them to show that a wrong direction or a
    180° flip would fail their checks."""
    pairs = []
    for f in frames:
        if f.angle is None:
            continue
        i = truth_row(f, truth, epoch_ns, speed)
        if i is None or (select is not None and not select(f, i)):
            continue
        pairs.append((f, i))
    if len(pairs) < 10:
        raise AssertionError(f"only {len(pairs)} frames to compare with the truth")
    ang = [(sign * f.angle + flip_deg) % 360.0 for f, _ in pairs]
    raw = [wrap180(a - truth.shaft(i)) for a, (_, i) in zip(ang, pairs)]
    zero = circular_median_deg(raw)
    pos = [360.0 * (sign * f.turns) + a - truth.shaft(i) for a, (f, i) in zip(ang, pairs)]
    pos_offset = statistics.median(pos)
    return Residuals(frames=pairs, zero_deg=zero, angle=[wrap180(r - zero) for r in raw],
                     position=[p - pos_offset for p in pos], position_offset_deg=pos_offset,
                     velocity=[(sign * f.velocity - truth.velocity(i), truth.velocity(i), i)
                               for f, i in pairs])


def gaps(timestamps: Sequence[float]) -> list[tuple[float, float]]:
    """(start timestamp, length) of every interval between consecutive frames."""
    return [(a, b - a) for a, b in zip(timestamps, timestamps[1:])]


# --------------------------------------------------------------------------------------------
# Timing attribution: what the gateway owns, what the host owns
#
# A frame's time splits into deadline → tick due (the gateway's catch-up decision) → wake (the
# host's scheduling of the guest and of the process) → send (the gateway's own work) → receive
# stamp (the kernel). The gateway's timing record has the first four; the receiver has the
# last. The host's part is judged against a reference: a bare periodic sender in the same guest
# at a higher priority than the gateway, whose wake-ups show when the guest itself was not
# scheduled. A delay of the gateway counts against it only as far as the reference was on time.

# The reference's period: its resolution. It only wakes and reads the clock (two system calls:
# in the guest each costs 50–250 µs, and the observers need what the gateway leaves).
REFERENCE_PERIOD_US = 2000
# The host accounts for a delay only where the reference was overdue by at least this much (its
# own wake-up latency on a scheduled guest stays below it); then for that stall plus one
# reference period (a stall can begin just after a reference deadline) plus this slack (after a
# stall the reference, at a higher priority, runs first: a few guest syscalls).
STALL_MIN_S = 0.001
ATTRIBUTION_SLACK_S = 0.002
# The gateway's own work between the wake-up and the send (a few µs of user code and no system
# call on the host; tens of µs in the guest): the median must stay far below a millisecond,
# every frame below 5 ms plus what the host accounts for meanwhile.
WAKE_SEND_MEDIAN_MAX_S = 0.001
WAKE_SEND_MAX_S = 0.005
# A frame's tick may wake after the frame's deadline by this much of the gateway's own doing
# (another callback of the same loop running: a command, a log line) plus what the host
# accounts for.
WAKE_LATE_MAX_S = 0.005
# How many such late ticks the host may cause unseen by the reference (TimingAudit).
LATE_TOLERATED, LATE_TOLERATED_SHARE = 3, 0.01


def reference_priority() -> int:
    """SCHED_FIFO priority of the reference: one above the gateway's (0 = normal policy)."""
    prio = int(process_settings().get("sched_priority", 0))
    return prio + 1 if prio > 0 else 0


class ReferenceSender:
    """agw_vcan_periodic_sender --no-send beside the gateway, every wake-up kept in a
    memory-mapped file that is read while it runs."""

    def __init__(self, log_dir: Path, name: str = "reference", period_us: int = REFERENCE_PERIOD_US,
                 iface: str | None = None):
        self.period_s = period_us / 1e6
        self.iface = iface or ("vcan1" if h.iface_exists("vcan1") else "vcan0")
        shm = Path("/dev/shm")
        base = shm if shm.is_dir() and os.access(shm, os.W_OK) else Path(log_dir)
        self.path = base / f"agw-{name}-{os.getpid()}-{time.monotonic_ns()}.lateness"
        argv = [str(build_tool("vcan_tests/agw_vcan_periodic_sender", "agw_vcan_periodic_sender")),
                "--iface", self.iface, "--id", "0x7FE", "--period-us", str(period_us),
                "--count", "0", "--no-send", "--lateness-file", str(self.path)]
        if reference_priority() > 0:
            argv += ["--sched-fifo", str(reference_priority())]
        self.summary: dict | None = None
        self._cache: tuple[int, list] = (0, [])
        self.proc = h.Process(argv, log_dir, name=name)
        h.wait_until(lambda: self._count() > 2 or not self.proc.alive(), 30,
                     "the reference sender to run")
        if not self.proc.alive():
            raise AssertionError(f"reference sender exited: {self.proc.errors()}")

    def _count(self) -> int:
        try:
            with open(self.path, "rb") as f:
                head = f.read(40)
        except OSError:
            return 0
        return struct.unpack_from("<Q", head, 8)[0] if len(head) == 40 and head[:8] == b"AGWLATE2" else 0

    def wakes(self) -> list[tuple[float, float, float]]:
        """(first deadline of the wake-up, wake time, done time) on CLOCK_REALTIME s, for every
        wake-up so far: from the deadline to the wake-up the guest did not run the reference
        although it was due, from the wake-up to done it ran it (a program of lower priority,
        the gateway, could run during neither)."""
        if self.summary is not None:  # stopped: what it recorded until then
            return self._cache[1]
        with open(self.path, "rb") as f, mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as m:
            magic, count, _cap, period_ns, offset = struct.unpack_from("<8sQQQq", m, 0)
            if magic != b"AGWLATE2":
                raise AssertionError(f"{self.path}: not a lateness file")
            n0, out = self._cache
            for deadline, wake, done, exp in struct.iter_unpack("<qqqQ", m[40 + 32 * n0: 40 + 32 * count]):
                out.append(((deadline - (exp - 1) * period_ns + offset) / 1e9, (wake + offset) / 1e9,
                            (done + offset) / 1e9))
            self._cache = (count, out)
        return out

    def stalls(self) -> "StallMap":
        """What the reference recorded so far (read once; query it as often as needed)."""
        return StallMap(list(self.wakes()), self.period_s,
                        f"reference sender ({self.period_s * 1e3:g} ms, {self.iface}, "
                        + (f"SCHED_FIFO {reference_priority()}" if reference_priority() else "normal policy")
                        + ")")

    def stop(self) -> dict:
        if self.summary is None:
            self.wakes()  # keep what it recorded
            rc, _ = self.proc.stop(signal.SIGTERM)
            out = self.proc.output().strip().splitlines()
            import json
            self.summary = json.loads(out[-1]) if out else {}
            self.summary["exit"] = rc
            with contextlib.suppress(OSError):
                self.path.unlink()
        return self.summary

    def close(self) -> None:
        with contextlib.suppress(Exception):
            self.stop()
        self.proc.close()
        with contextlib.suppress(OSError):
            self.path.unlink()

    def __enter__(self) -> "ReferenceSender":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class StallMap:
    """The reference's wake-ups: when the guest was not available to the gateway — the
    reference due but not run (the guest not scheduled, or busy in its kernel), then running."""

    def __init__(self, wakes: list[tuple[float, float, float]], period_s: float,
                 name: str = "reference"):
        self.w, self.period_s, self.name = wakes, period_s, name
        self.starts = [d for d, _, _ in wakes]

    def _around(self, a: float, b: float):
        i = max(0, bisect.bisect_left(self.starts, a) - 64)  # the intervals are short
        for due, wake, done in self.w[i:]:
            if due > b:
                break
            if done > a:
                yield due, wake, done

    def stall(self, a: float, b: float) -> float:
        """The longest time within [a, b] (CLOCK_REALTIME s) the reference was overdue."""
        return max((min(wake, b) - max(due, a) for due, wake, _ in self._around(a, b)), default=0.0)

    def excuse(self, a: float, b: float) -> float:
        """How much of a delay within [a, b] the host accounts for: 0 unless the reference was
        overdue by STALL_MIN_S or more within it; then the time within [a, b] the reference was
        overdue or running, plus one reference period per such stall (a stall can begin just
        after a reference deadline and show only from the next one) and ATTRIBUTION_SLACK_S."""
        covered, end, stalls = 0.0, a, 0
        for due, wake, done in self._around(a, b):
            if wake - due >= STALL_MIN_S and min(wake, b) - max(due, a) > 0:
                stalls += 1
            lo, hi = max(due, end), min(done, b)
            if hi > lo:
                covered += hi - lo
                end = hi
        return covered + stalls * self.period_s + ATTRIBUTION_SLACK_S if stalls else 0.0

    def lateness(self) -> list[float]:
        return [wake - due for due, wake, _ in self.w]

    def describe(self) -> str:
        return f"{self.name}: {len(self.w)} wake-ups, lateness {stats_ms(self.lateness())}"


def ms(x: float) -> str:
    return f"{x * 1e3:.2f}"


def stats_ms(values: Sequence[float]) -> str:
    """p50 / p99 / max of seconds, in ms."""
    if not values:
        return "-"
    return (f"p50 {ms(h.percentile(values, 0.5))} / p99 {ms(h.percentile(values, 0.99))} / max "
            f"{ms(max(values))} ms")


class TimingAudit:
    """The AngleData frames of one run, attributed.

    records: the gateway's timing record (all of it); frames: received AngleData frames paired
    with their records (pair_with_records); window: (t0, t1) CLOCK_REALTIME s to judge;
    reference: the ReferenceSender that ran beside the gateway or what it recorded (None:
    nothing is excused)."""

    def __init__(self, records: Sequence[TimingRecord], frames: Sequence[AngleFrame],
                 period_s: float, reference: "ReferenceSender | StallMap | None",
                 window: tuple[float, float] = (-math.inf, math.inf), tick_s: float = 0.001):
        if isinstance(reference, ReferenceSender):
            reference = reference.stalls()
        self.period_s, self.tick_s, self.reference = period_s, tick_s, reference
        self.t0, self.t1 = window
        self.records = [r for r in records
                        if r.deadline_mono_ns > 0 and self.t0 <= r.real(r.send_mono_ns) <= self.t1]
        self.frames = [f for f in frames if f.record is not None and self.t0 <= f.rx_ts <= self.t1]

    def excuse(self, a: float, b: float) -> float:
        return self.reference.excuse(a, b) if self.reference is not None else 0.0

    # ---- what the host owns (reported)
    def due_to_wake(self) -> list[float]:
        return [(r.wake_mono_ns - r.tick_due_mono_ns) / 1e9 for r in self.records]

    def wake_to_send(self) -> list[float]:
        return [(r.send_mono_ns - r.wake_mono_ns) / 1e9 for r in self.records]

    def send_to_rx(self) -> list[float]:
        return [f.rx_ts - f.record.send_real_ns / 1e9 for f in self.frames]

    def deadline_to_rx(self) -> list[float]:
        return [f.rx_ts - f.record.real(f.record.deadline_mono_ns) for f in self.frames]

    def skips(self) -> int:
        return sum(r.skipped for r in self.records)

    def excused_skips(self) -> int:
        return sum(r.skipped for r in self.records if r.skipped and not self._skip_problem(r))

    def describe(self) -> str:
        lines = [f"{len(self.records)} records, {len(self.frames)} frames received; late frames "
                 f"{sum(1 for r in self.records if r.skipped)} (skipped deadlines {self.skips()}, "
                 f"excused by the host {self.excused_skips()})",
                 f"  deadline → wake-up (host; judged against the reference): "
                 f"{stats_ms([(r.wake_mono_ns - r.deadline_mono_ns) / 1e9 for r in self.records])}",
                 f"    of which deadline → tick due (whole ticks late): "
                 f"{stats_ms([(r.tick_due_mono_ns - r.deadline_mono_ns) / 1e9 for r in self.records])}",
                 f"    of which tick due → wake: {stats_ms(self.due_to_wake())}",
                 f"  wake → send (gateway): {stats_ms(self.wake_to_send())}",
                 f"  send → receive stamp (kernel): {stats_ms(self.send_to_rx())}",
                 f"  deadline → receive stamp: {stats_ms(self.deadline_to_rx())}"]
        if self.reference is not None:
            lines.append("  " + self.reference.describe())
        if not hasattr(self, "late_unexcused"):
            self.gateway_problems()
        late = self.late_unexcused
        lines.append(f"  late ticks the reference does not account for: {len(late)} (tolerated: "
                     f"{LATE_TOLERATED} or {LATE_TOLERATED_SHARE:.0%} of the records)"
                     + "".join(f"\n    {p}" for p in late[:5]))
        return "\n".join(lines)

    # ---- what the gateway owns (asserted)
    def _skip_problem(self, r: TimingRecord) -> str | None:
        period_ns = round(self.period_s * 1e9)
        first_missed = r.real(r.deadline_mono_ns - r.skipped * period_ns)
        wake = r.real(r.wake_mono_ns)
        silent = wake - first_missed
        if silent <= self.excuse(first_missed, wake):
            return None
        return (f"frame {r.sequence} skipped {r.skipped} deadlines: no tick ran for {ms(silent)} ms "
                f"before {wake:.3f}; the host accounts for "
                f"{ms(self.excuse(first_missed, wake))} ms of it")

    def gateway_problems(self) -> list[str]:
        """Every violation of what the gateway controls, in words (empty: all well)."""
        out: list[str] = []
        late: list[str] = []
        period_ns = round(self.period_s * 1e9)
        slack_ns = round(self.tick_s * 1e9) // 2
        recs = sorted(self.records, key=lambda r: r.sequence)
        for a, b in zip(recs, recs[1:]):
            if b.sequence != a.sequence + 1:
                out.append(f"records {a.sequence} → {b.sequence}: missing records")
            elif b.deadline_mono_ns - a.deadline_mono_ns != (1 + b.skipped) * period_ns:
                out.append(f"frame {b.sequence}: deadline {(b.deadline_mono_ns - a.deadline_mono_ns) / 1e6:.3f} ms "
                           f"after the previous one with {b.skipped} skipped (grid broken)")
        for r in recs:
            if not -slack_ns <= r.tick_due_mono_ns - r.deadline_mono_ns < period_ns:
                out.append(f"frame {r.sequence}: sent by the tick for {(r.tick_due_mono_ns - r.deadline_mono_ns) / 1e6:.3f} ms "
                           f"after its deadline (not the latest deadline due)")
            if r.wake_mono_ns < r.tick_due_mono_ns or r.send_mono_ns < r.wake_mono_ns:
                out.append(f"frame {r.sequence}: times out of order (due, wake, send)")
            if r.skipped and (p := self._skip_problem(r)):
                late.append(p)
            # Late: from the frame's deadline (the tick that should have sent it) to the wake-up
            # of the tick that did — whole ticks missed included.
            deadline = r.real(r.deadline_mono_ns)
            wake, send = r.real(r.wake_mono_ns), r.real(r.send_mono_ns)
            if wake - deadline > WAKE_LATE_MAX_S + self.excuse(deadline, wake):
                late.append(f"frame {r.sequence}: woke {ms(wake - deadline)} ms after its deadline at "
                            f"{wake:.3f}; the host accounts for {ms(self.excuse(deadline, wake))} ms")
            if send - wake > WAKE_SEND_MAX_S + self.excuse(wake, send):
                out.append(f"frame {r.sequence}: {ms(send - wake)} ms from wake-up to send at {wake:.3f}; "
                           f"the host accounts for {ms(self.excuse(wake, send))} ms")
        # Deadline → wake-up is the host's unless the gateway's own work delayed the tick. The
        # reference sender sees the guest's stalls but not every stall of the gateway's own host
        # process (each UML guest process is a host process, scheduled on its own), so a few
        # unexcused late ticks on a busy host are reported, not judged; a gateway slow on its own
        # path is late on most of its ticks.
        self.late_unexcused = late
        if len(late) > max(LATE_TOLERATED, LATE_TOLERATED_SHARE * len(recs)):
            out.extend(late)
        ws = self.wake_to_send()
        if ws and statistics.median(ws) > WAKE_SEND_MEDIAN_MAX_S:
            out.append(f"wake → send median {ms(statistics.median(ws))} ms > {ms(WAKE_SEND_MEDIAN_MAX_S)} ms")
        return out

    def assert_gateway_timing(self) -> None:
        problems = self.gateway_problems()
        assert not problems, (f"{len(problems)} timing problems the gateway owns:\n  "
                              + "\n  ".join(problems[:15]) + "\n" + self.describe())


def gaps_not_excused(timestamps: Sequence[float], limit_s: float,
                     reference: "ReferenceSender | StallMap | None") -> tuple[list, list]:
    """Gaps between consecutive frames longer than limit_s, split into those the host does not
    account for and those it does: (start, length, host stall within it) each. A gap is the
    host's when what exceeds the limit is covered by the reference's overdue time then."""
    if isinstance(reference, ReferenceSender):
        reference = reference.stalls()
    own, excused = [], []
    for a, d in gaps(timestamps):
        if d <= limit_s:
            continue
        stall = reference.stall(a, a + d) if reference is not None else 0.0
        cover = reference.excuse(a, a + d) if reference is not None else 0.0
        (own if d - cover > limit_s else excused).append((a, d, stall))
    return own, excused


def periods_skipped(gaps: Iterable[tuple[float, float, float]], period_s: float) -> int:
    """The deadlines a stream with that period skipped in these gaps (start, length, …) — a gap
    of n periods skips n − 1 — e.g. the gaps gaps_not_excused() found the host accounts for."""
    return sum(max(0, round(d / period_s) - 1) for _, d, _ in gaps)


def syscall_counter() -> Path:
    return build_tool("vcan_tests/libagw_vcan_syscall_count.so", "agw_vcan_syscall_count")


def read_syscall_counts(path: Path) -> dict[str, int]:
    return {l.split()[0]: int(l.split()[1]) for l in Path(path).read_text().splitlines() if l.strip()}


def read_strace_counts(path: Path) -> dict[str, int]:
    """The calls column of `strace -c` output by system call name."""
    out = {}
    for line in Path(path).read_text().splitlines():
        f = line.split()
        if len(f) >= 5 and f[0][:1].isdigit() and f[-1] not in ("total", "syscall"):
            with contextlib.suppress(ValueError):
                out[f[-1]] = int(f[3])
    return out


def gateway_syscalls(log_dir: Path, name: str, settings: dict, seconds: float,
                     strace: bool = False, timing: bool = False) -> tuple[dict[str, int], dict, str]:
    """Runs a gateway and counts its system calls by name: with libagw_vcan_syscall_count over
    its whole life (full speed; subtract a short run to get the steady state), or with `strace
    -c -f -p` attached for `seconds` after its start (the steady state only; strace slows it).
    Returns the counts, its own 'work:' figures and its log."""
    counts = Path(log_dir) / f"{name}.counts"
    env = None if strace else {"LD_PRELOAD": str(syscall_counter()), "AGW_SYSCOUNT_FILE": str(counts)}
    with Gateway(log_dir, name, settings=settings, timing=timing, env=env) as gw:
        h.wait_until(lambda: "running:" in gw.log() or not gw.alive(), 60, f"{name} to start")
        if strace:
            traced = strace_attached(gw.pid, log_dir, name, seconds)
        else:
            time.sleep(seconds)
        rc, _ = gw.stop(timeout=60)
        assert rc == 0, gw.log()
        work, text = gw.work(), gw.log()
    assert work is not None, f"{name}: no work line:\n{text}"
    return (traced if strace else read_syscall_counts(counts)), work, text


def strace_attached(pid: int, log_dir: Path, name: str, seconds: float) -> dict[str, int]:
    """`strace -c -f -p pid` for `seconds` (the steady state of a running program): the calls by
    system call name."""
    out = Path(log_dir) / f"{name}.strace"
    with h.Process(["strace", "-c", "-f", "-p", str(pid), "-o", str(out)], log_dir,
                   name=f"{name}-strace", observer=True) as tracer:
        h.wait_until(lambda: "attached" in tracer.errors() or not tracer.alive(), 30,
                     "strace to attach")
        time.sleep(seconds)
        tracer.stop(signal.SIGINT, 60)
    return read_strace_counts(out)


def work_samples(log_text: str) -> list[tuple[int, int]]:
    """(ticks, system calls) of every status line of a gateway's log: its own work counters."""
    return [(int(t), int(c)) for c, t in re.findall(r"work (\d+) system calls in (\d+) ticks",
                                                     log_text)]


def calls_per_tick(samples: Sequence[tuple[int, int]]) -> float:
    """System calls per tick between the first and the last of work_samples()."""
    (t0, c0), (t1, c1) = samples[0], samples[-1]
    return (c1 - c0) / max(1, t1 - t0)


def steady_difference(short: dict[str, int], long: dict[str, int]) -> dict[str, int]:
    """Per name, the calls of the long run minus those of the short one (start-up and exit cancel)."""
    return {k: long.get(k, 0) - short.get(k, 0) for k in set(short) | set(long)
            if long.get(k, 0) - short.get(k, 0) != 0}


def report(log_dir: Path, line: str) -> None:
    """Print a figure (pytest -rA shows it) and append it to <log_dir>/figures.txt."""
    print(line)
    with open(Path(log_dir) / "figures.txt", "a") as f:
        f.write(line + "\n")


def compare_candump_decoders(log_path: Path) -> dict:
    """Decode a `candump -L` log with `dbc-tool decode --json` and with canmatrix, frame by frame,
    and require the same message, the same set of signals, integers exactly equal, other values
    within 1e-9 relative, and the same choice names. Returns a summary; AssertionError lists the
    first differences."""
    db = dbc()
    frames = h.parse_candump_log(log_path)
    p = subprocess.run([str(dbc_tool()), "decode", "--json", str(DBC_PATH), str(log_path)],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, f"dbc-tool decode exited {p.returncode}: {p.stderr.strip()}"
    import json
    decoded = [json.loads(line) for line in p.stdout.splitlines() if line.strip()]
    assert len(decoded) == len(frames), (f"dbc-tool decoded {len(decoded)} lines for "
                                         f"{len(frames)} frames in {log_path}")
    problems: list[str] = []
    by_name: dict[str, int] = {}
    values = 0
    for k, (f, j) in enumerate(zip(frames, decoded)):
        where = f"frame {k + 1} ({f.candump()})"
        if j.get("id") != f.can_id or j.get("data", "").upper() != f.data.hex().upper():
            problems.append(f"{where}: dbc-tool read id {j.get('id')} data {j.get('data')}")
            continue
        known = f.can_id in db._by_id
        if not known:
            if j.get("name") is not None:
                problems.append(f"{where}: unknown to canmatrix, dbc-tool says {j.get('name')}")
            continue
        name = db._by_id[f.can_id].name
        by_name[name] = by_name.get(name, 0) + 1
        if j.get("name") != name:
            problems.append(f"{where}: dbc-tool name {j.get('name')!r}, canmatrix {name!r}")
            continue
        cm = db.decode(f.can_id, f.data)
        tool = j.get("signals", {})
        if set(cm) != set(tool):
            problems.append(f"{where}: signals differ: canmatrix {sorted(cm)}, dbc-tool {sorted(tool)}")
            continue
        for s, v in cm.items():
            values += 1
            t = tool[s]
            if isinstance(v, int):
                ok = t == v
            else:
                ok = t == v or abs(t - v) <= 1e-9 * max(abs(t), abs(v))
            if not ok:
                problems.append(f"{where}: {s}: canmatrix {v!r}, dbc-tool {t!r}")
        named = db.decode_named(f.can_id, f.data)
        cm_choices = {s: v for s, v in named.items() if isinstance(v, str)}
        if cm_choices != j.get("choices", {}):
            problems.append(f"{where}: choices: canmatrix {cm_choices}, dbc-tool {j.get('choices')}")
    assert not problems, f"{len(problems)} differences, first ones:\n" + "\n".join(problems[:20])
    return {"frames": len(frames), "signal_values": values, "by_name": by_name}
