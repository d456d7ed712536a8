"""Building blocks for the end-to-end tests that run on a vcan interface (through scripts/vcan-run).

Contract (what the tests may rely on):
  * require_vcan(iface) fails loudly (VcanUnavailable) when the kernel has no SocketCAN or the
    interface is missing: a missing CAN stack is a failure, never a skip.
  * FrameCollector receives every frame on an interface with python-can in a background thread;
    Message.timestamp is the kernel's receive time (SO_TIMESTAMPNS, CLOCK_REALTIME).
    wait_for()/wait_count() block until frames match a predicate or raise FrameTimeout with a
    summary of what did arrive. Receive errors (ENETDOWN while the link is down ...) are kept in
    .errors, the collector keeps running.
  * Candump runs the real `candump -L` in the background; frames() parses its log.
  * Process starts a program with stdout/stderr in the test's log dir and always reaps it.
  * Observers (the test process itself once conftest lowered it, the FrameCollector thread,
    candump) run at nice 19 ($AGW_VCAN_OBSERVER_NICE) so that they do not delay the program
    under test on the guest's single vCPU; Process children go back to the original nice.
  * log_dir_for(name) is a fresh directory under the build dir for one test's logs.
Only the standard library and Debian's python3-can are used (run with /usr/bin/python3).
"""

from __future__ import annotations

import dataclasses
import os
import re
import shutil
import signal
import socket
import statistics
import subprocess
import threading
import time
from pathlib import Path
from typing import Callable, Iterable, Sequence

import can

REPO = Path(__file__).resolve().parents[1]


class VcanUnavailable(RuntimeError):
    """The kernel has no SocketCAN or the interface is missing: the test must fail."""


class FrameTimeout(AssertionError):
    """No frame matched in time (an AssertionError so that pytest shows it as a test failure)."""


# --------------------------------------------------------------------------------------------
# Environment


# Nice value of the test's own observers (the FrameCollector thread, candump): in a UML guest
# they share one vCPU with the program under test, and at equal priority a busy observer delays
# its timer wake-ups by tens of ms (vcan_tests/DESIGN.md). 19 = lowest; "" = leave unchanged.
OBSERVER_NICE = os.environ.get("AGW_VCAN_OBSERVER_NICE", "19")


BASE_NICE = os.getpriority(os.PRIO_PROCESS, 0)  # the test process's nice value at start


def restore_priority() -> None:
    """In a child before exec: back to the test's original nice value (lowering a nice value
    needs CAP_SYS_NICE — guest root in UML has it; elsewhere the child keeps the observers'
    value, which is then everybody's)."""
    try:
        os.setpriority(os.PRIO_PROCESS, 0, BASE_NICE)
    except OSError:
        pass


def lower_priority(tid: int = 0) -> None:
    """Set the observer nice value on a thread (native id) or the calling process (0); raising
    a nice value needs no privilege. Ignored when AGW_VCAN_OBSERVER_NICE is empty."""
    if OBSERVER_NICE.strip():
        try:
            os.setpriority(os.PRIO_PROCESS, tid, int(OBSERVER_NICE))
        except OSError:
            pass


def vcan_mode() -> str:
    """'host' or 'uml' under scripts/vcan-run, '' when run some other way."""
    return os.environ.get("AGW_VCAN_MODE", "")


def require_vcan(iface: str = "vcan0") -> None:
    """Raise VcanUnavailable (with the reason) unless a CAN_RAW socket can bind to iface."""
    try:
        sock = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
    except OSError as e:
        raise VcanUnavailable(
            f"this kernel has no SocketCAN ({e}); run the test through scripts/vcan-run, which "
            "uses the host's vcan or boots a user-mode Linux kernel that has it") from e
    with sock:
        try:
            sock.bind((iface,))
        except OSError as e:
            raise VcanUnavailable(
                f"cannot bind a CAN_RAW socket to {iface}: {e} (AGW_VCAN_MODE={vcan_mode()!r}, "
                f"AGW_VCAN_IFACES={os.environ.get('AGW_VCAN_IFACES', '')!r})") from e
    kind = Path(f"/sys/class/net/{iface}/type").read_text().strip()
    if kind != "280":  # ARPHRD_CAN
        raise VcanUnavailable(f"{iface} is not a CAN interface (ARPHRD {kind})")


def log_dir_for(name: str) -> Path:
    """A fresh, empty directory for one test's logs: $AGW_VCAN_LOG_DIR/<name>, else
    $AGW_BINARY_DIR/vcan_tests/logs/<name>, else ./vcan-logs/<name>."""
    base = os.environ.get("AGW_VCAN_LOG_DIR")
    if not base:
        binary_dir = os.environ.get("AGW_BINARY_DIR")
        base = str(Path(binary_dir) / "vcan_tests" / "logs") if binary_dir else "vcan-logs"
    safe = re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("_") or "test"
    d = Path(base).resolve() / safe
    if d.exists():
        shutil.rmtree(d)
    d.mkdir(parents=True)
    return d


def host_load() -> str:
    """The load average (1/5/15 min) of the machine the tests run on: the host's (vcan-run
    passes it into the guest as AGW_VCAN_HOST_LOADAVG), else this kernel's /proc/loadavg."""
    v = os.environ.get("AGW_VCAN_HOST_LOADAVG")
    if not v:
        try:
            v = Path("/proc/loadavg").read_text()
        except OSError:
            return "?"
    return " ".join(v.split()[:3])


def iface_exists(iface: str) -> bool:
    return Path(f"/sys/class/net/{iface}").exists()


def can_receivers(iface: str) -> int:
    """Number of CAN receivers (sockets, filters) the kernel has registered on iface."""
    n = 0
    for f in Path("/proc/net/can").glob("rcvlist_*"):
        for line in f.read_text().splitlines():
            if line.split()[:1] == [iface]:
                n += 1
    return n


def wait_until(cond: Callable[[], bool], timeout: float, what: str, interval: float = 0.01) -> None:
    """Poll cond() until it is true; raise AssertionError naming `what` after timeout seconds."""
    deadline = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(interval)


def run(argv: Sequence[str], timeout: float = 60.0, check: bool = True) -> subprocess.CompletedProcess:
    """Run a short command (ip, tc, cansend ...), capture its output, fail with it if check.
    The timeout is a liveness cap (a starved guest took over 10 s for one `tc qdisc add`)."""
    p = subprocess.run(list(argv), capture_output=True, text=True, timeout=timeout)
    if check and p.returncode != 0:
        raise AssertionError(f"{' '.join(argv)} exited {p.returncode}: {p.stderr.strip()}")
    return p


def cansend(iface: str, frame: str) -> None:
    """Send one frame with can-utils' cansend, e.g. cansend('vcan0', '123#DEADBEEF')."""
    run(["cansend", iface, frame])


# --------------------------------------------------------------------------------------------
# Frames and candump -L logs


@dataclasses.dataclass(frozen=True)
class Frame:
    timestamp: float  # seconds, CLOCK_REALTIME
    iface: str
    can_id: int
    data: bytes
    extended: bool = False
    remote: bool = False
    fd: bool = False

    def candump(self) -> str:
        """The frame as a `candump -L` line (CAN FD frames with flags 0)."""
        ident = f"{self.can_id:08X}" if self.extended else f"{self.can_id:03X}"
        if self.fd:
            body = "#0" + self.data.hex().upper()
        elif self.remote:
            body = "R"
        else:
            body = self.data.hex().upper()
        return f"({self.timestamp:.6f}) {self.iface} {ident}#{body}"


_CANDUMP_LINE = re.compile(
    r"^\((?P<ts>\d+\.\d+)\)\s+(?P<iface>\S+)\s+(?P<id>[0-9A-Fa-f]{3}|[0-9A-Fa-f]{8})"
    r"#(?P<rest>\S*)$")


def parse_candump_line(line: str) -> Frame:
    """Parse one `candump -L` line; ValueError (with the line) if it is not one."""
    m = _CANDUMP_LINE.match(line.strip())
    if not m:
        raise ValueError(f"not a candump -L line: {line!r}")
    ident, rest = m["id"], m["rest"]
    fd = rest.startswith("#")
    remote = rest.startswith("R")
    payload = rest[2:] if fd else ("" if remote else rest)
    return Frame(timestamp=float(m["ts"]), iface=m["iface"], can_id=int(ident, 16),
                 data=bytes.fromhex(payload.replace(".", "")), extended=len(ident) == 8,
                 remote=remote, fd=fd)


def parse_candump_log(path: Path) -> list[Frame]:
    return [parse_candump_line(l) for l in Path(path).read_text().splitlines() if l.strip()]


# --------------------------------------------------------------------------------------------
# Receiving with python-can


# How long a test waits for a frame it expects: the frames' kernel stamps judge the gateway;
# this only bounds how late a busy host may run the (low-priority) observer.
OBSERVER_WAIT_S = 20.0
# How much longer a wait may last by the observer's own clock when no frame arrives to tell bus
# time (FrameCollector.wait_count): a liveness cap, not a timing bound.
OBSERVER_LAG_S = 120.0
RECEIVE_BUFFER_BYTES = 16 << 20  # ≈ 30 s of the gateway's frames (≈ 500 B of skb each)


class FrameCollector:
    """All frames received on one interface, collected by a background thread.

    with FrameCollector("vcan0") as rx:
        mark = rx.mark()
        ...
        msg = rx.wait_for(lambda m: m.arbitration_id == 0x123, timeout=1.0, since=mark)
    """

    opened: list["FrameCollector"] = []  # every collector of the session, in order (conftest)

    def __init__(self, iface: str = "vcan0", can_filters: list[dict] | None = None,
                 receive_own_messages: bool = False, fd: bool = False):
        FrameCollector.opened.append(self)
        self.iface = iface
        self.bus = can.Bus(interface="socketcan", channel=iface, can_filters=can_filters,
                           receive_own_messages=receive_own_messages, fd=fd)
        # A large receive buffer: on a busy host the guest runs this (low-priority) observer
        # seconds late, and the kernel must keep every frame meanwhile (guest root may force it).
        for opt in (getattr(socket, "SO_RCVBUFFORCE", 33), socket.SO_RCVBUF):
            try:
                self.bus.socket.setsockopt(socket.SOL_SOCKET, opt, RECEIVE_BUFFER_BYTES)
                break
            except (OSError, AttributeError):
                continue
        self._messages: list[can.Message] = []
        self.errors: list[tuple[float, str]] = []  # (time.time(), error) from recv
        self._cv = threading.Condition()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"rx-{iface}", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        lower_priority(threading.get_native_id())
        while not self._stop.is_set():
            try:
                msg = self.bus.recv(timeout=0.05)
            except (can.CanError, OSError) as e:  # e.g. ENETDOWN while the link is down
                with self._cv:
                    self.errors.append((time.time(), str(e)))
                time.sleep(0.01)
                continue
            if msg is not None:
                with self._cv:
                    self._messages.append(msg)
                    self._cv.notify_all()

    def mark(self) -> int:
        """Index of the next frame to arrive (pass as `since=`)."""
        with self._cv:
            return len(self._messages)

    def messages(self, pred: Callable[[can.Message], bool] | None = None,
                 since: int = 0) -> list[can.Message]:
        with self._cv:
            return [m for m in self._messages[since:] if pred is None or pred(m)]

    def wait_count(self, count: int, pred: Callable[[can.Message], bool] | None = None,
                   timeout: float = 1.0, since: int = 0, what: str = "") -> list[can.Message]:
        """The first `count` frames (from index `since`) matching pred; FrameTimeout if fewer
        arrive within timeout seconds of bus time: the wait ends when this collector has seen a
        frame stamped (kernel receive stamp, the guest's CLOCK_REALTIME) more than `timeout`
        after the wait began — the bus went on without the frame — or, when nothing arrives at
        all, after timeout + OBSERVER_LAG_S of this observer's own clock. A collector that a
        starved guest runs seconds late therefore never mistakes its own lag for a silent
        gateway, and a gateway that does not answer still fails."""
        bus_deadline = time.time() + timeout
        deadline = time.monotonic() + timeout + OBSERVER_LAG_S
        with self._cv:
            while True:
                found = [m for m in self._messages[since:] if pred is None or pred(m)]
                if len(found) >= count:
                    return found[:count]
                newest = self._messages[-1].timestamp if len(self._messages) > since else 0.0
                left = min(deadline - time.monotonic(), 0.5)
                if newest > bus_deadline or deadline - time.monotonic() <= 0:
                    tail = "; ".join(str(m) for m in self._messages[-3:]) or "none"
                    raise FrameTimeout(
                        f"{self.iface}: {len(found)} of {count} frames matching "
                        f"{what or 'the predicate'} within {timeout} s of bus time "
                        f"({len(self._messages) - since} frames arrived; last: {tail}; "
                        f"receive errors: {self.errors[-3:]})")
                self._cv.wait(left)

    def wait_bus_time(self, t: float, cap: float = OBSERVER_WAIT_S) -> None:
        """Wait until this collector has seen a frame stamped after t (guest CLOCK_REALTIME, as
        time.time()): every frame on the bus before t has then been received, however late the
        guest runs this observer. At most `cap` seconds of its own clock when nothing arrives."""
        deadline = time.monotonic() + cap
        with self._cv:
            while not (self._messages and self._messages[-1].timestamp > t):
                left = deadline - time.monotonic()
                if left <= 0:
                    return
                self._cv.wait(min(left, 0.5))

    def wait_for(self, pred: Callable[[can.Message], bool], timeout: float = 1.0,
                 since: int = 0, what: str = "") -> can.Message:
        return self.wait_count(1, pred, timeout, since, what)[0]

    def drain(self, quiet_s: float = 0.3, timeout: float = OBSERVER_WAIT_S) -> None:
        """Wait until no frame has arrived for quiet_s (the sender stopped and this collector,
        which a busy guest may run seconds late, has caught up), at most `timeout` seconds."""
        deadline = time.monotonic() + timeout
        with self._cv:
            n = len(self._messages)
            while time.monotonic() < deadline:
                self._cv.wait(quiet_s)
                if len(self._messages) == n:
                    return
                n = len(self._messages)

    def send(self, can_id: int, data: bytes, extended: bool = False) -> None:
        self.bus.send(can.Message(arbitration_id=can_id, data=data, is_extended_id=extended))

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2)
        self.bus.shutdown()

    def __enter__(self) -> "FrameCollector":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


# --------------------------------------------------------------------------------------------
# Processes


class Process:
    """A program under test, output in <log_dir>/<name>.out and .err; always reaped on exit."""

    def __init__(self, argv: Sequence[str], log_dir: Path, name: str | None = None,
                 env: dict[str, str] | None = None, cwd: Path | None = None,
                 observer: bool = False):
        self.argv = [str(a) for a in argv]
        self.name = name or Path(self.argv[0]).name
        self.log_dir = Path(log_dir)
        self.stdout_path = self.log_dir / f"{self.name}.out"
        self.stderr_path = self.log_dir / f"{self.name}.err"
        full_env = dict(os.environ)
        if env:
            full_env.update(env)
        with open(self.stdout_path, "wb") as out, open(self.stderr_path, "wb") as err:
            self.popen = subprocess.Popen(self.argv, stdout=out, stderr=err,
                                          stdin=subprocess.DEVNULL, env=full_env, cwd=cwd,
                                          preexec_fn=lower_priority if observer
                                          else restore_priority)
        self.started = time.monotonic()

    @property
    def pid(self) -> int:
        return self.popen.pid

    def alive(self) -> bool:
        return self.popen.poll() is None

    def wait(self, timeout: float) -> int:
        """Exit status (negative = killed by that signal); AssertionError if still running."""
        try:
            return self.popen.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            raise AssertionError(f"{self.name} still running after {timeout} s") from None

    def stop(self, sig: int = signal.SIGTERM, timeout: float = 5.0) -> tuple[int, float]:
        """Send sig, wait for exit; returns (exit status, seconds from signal to exit)."""
        t0 = time.monotonic()
        if self.alive():
            self.popen.send_signal(sig)
        rc = self.wait(timeout)
        return rc, time.monotonic() - t0

    def output(self) -> str:
        return self.stdout_path.read_text(errors="replace")

    def errors(self) -> str:
        return self.stderr_path.read_text(errors="replace")

    def close(self) -> None:
        if self.alive():
            self.popen.kill()
        self.popen.wait()

    def __enter__(self) -> "Process":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class Candump(Process):
    """`candump -L <iface>` in the background; started() returns once it is receiving."""

    def __init__(self, log_dir: Path, iface: str = "vcan0", extra: Iterable[str] = (),
                 name: str | None = None):
        before = can_receivers(iface)
        super().__init__(["candump", "-L", *extra, iface], log_dir, name=name or f"candump-{iface}",
                         observer=True)
        wait_until(lambda: can_receivers(iface) > before or not self.alive(), 5.0,
                   f"candump to bind to {iface}")
        if not self.alive():
            raise AssertionError(f"candump exited early: {self.errors().strip()}")
        self.iface = iface

    def stop_and_parse(self, timeout: float = 5.0) -> list[Frame]:
        """Stop candump (SIGINT: it flushes its log) and return the frames it logged."""
        self.stop(signal.SIGINT, timeout)
        return parse_candump_log(self.stdout_path)


# --------------------------------------------------------------------------------------------
# Timing statistics


def percentile(values: Sequence[float], p: float) -> float:
    """The p-quantile (0 ≤ p ≤ 1) as the nearest-rank element of the sorted values (no
    interpolation: every figure is a value that occurred); NaN when there are none."""
    v = sorted(values)
    if not v:
        return float("nan")
    return v[min(len(v) - 1, int(round(p * (len(v) - 1))))]


@dataclasses.dataclass(frozen=True)
class PeriodStats:
    count: int  # number of periods (frames - 1)
    mean: float  # s
    min: float
    max: float
    p99_abs_dev: float  # p99 of |period - nominal| (s)
    max_abs_dev: float

    def describe(self, nominal: float) -> str:
        return (f"{self.count} periods, mean {self.mean * 1e3:.3f} ms (nominal {nominal * 1e3:g}),"
                f" min {self.min * 1e3:.3f}, max {self.max * 1e3:.3f}, |dev| p99 "
                f"{self.p99_abs_dev * 1e3:.3f} ms, max {self.max_abs_dev * 1e3:.3f} ms")


def period_stats(timestamps: Sequence[float], nominal: float) -> PeriodStats:
    """Statistics of the intervals between consecutive timestamps against a nominal period."""
    if len(timestamps) < 3:
        raise AssertionError(f"need at least 3 timestamps for period statistics, got {len(timestamps)}")
    periods = [b - a for a, b in zip(timestamps, timestamps[1:])]
    devs = [abs(p - nominal) for p in periods]
    return PeriodStats(count=len(periods), mean=statistics.fmean(periods), min=min(periods),
                       max=max(periods), p99_abs_dev=percentile(devs, 0.99), max_abs_dev=max(devs))


__all__ = [
    "Candump", "Frame", "FrameCollector", "FrameTimeout", "PeriodStats", "Process",
    "VcanUnavailable", "can_receivers", "cansend", "host_load", "iface_exists", "log_dir_for",
    "parse_candump_line", "parse_candump_log", "percentile", "period_stats", "require_vcan", "run",
    "vcan_mode", "wait_until",
]
