#!/usr/bin/python3
"""Measure what the vcan end-to-end tests can rely on, where they run (vcan_tests/DESIGN.md,
"Facts measured", quotes its output).

  /usr/bin/python3 vcan_tests/tools/measure_facts.py --build-dir build-vcan [--json out.json]

On the host it times whole scripts/vcan-run runs, compares the guest's CLOCK_REALTIME with the
host's, then runs itself inside the runner (--guest) for: can-utils, python-can timestamps,
link down/up/del semantics for CAN_RAW sockets, ENOBUFS through a tc tbf qdisc, signal delivery,
syscall cost, and timer precision (timerfd sender, kernel CAN_BCM cyclic sender) measured from
candump -L timestamps — once alone and once with a busy loop on the host. Needs the
agw_vcan_periodic_sender tool from the build dir.
"""

from __future__ import annotations

import argparse
import collections
import errno
import json
import os
import re
import signal
import socket
import statistics
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import vcan_harness as h  # noqa: E402

RUNNER = str(h.REPO / "scripts" / "vcan-run")
FRAME = struct.Struct("=IB3x8s")


def syscall_cost_us(n=20000):
    t = time.perf_counter()
    for _ in range(n):
        os.getppid()
    return (time.perf_counter() - t) / n * 1e6


# ------------------------------------------------------------------------------------------
# Guest side


def raw_socket(iface="vcan0", blocking=False, sndbuf=None):
    s = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
    if sndbuf is not None:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, sndbuf)
    s.bind((iface,))
    s.setblocking(blocking)
    return s


def try_send(s, can_id=0x10):
    try:
        s.send(FRAME.pack(can_id, 1, b"\x01" + b"\0" * 7))
        return "ok"
    except OSError as e:
        return errno.errorcode[e.errno]


def try_recv(s, timeout=0.3):
    import select
    if not select.select([s], [], [], timeout)[0]:
        return "nothing"
    try:
        return "frame 0x%x" % FRAME.unpack(s.recv(16))[0]
    except OSError as e:
        return errno.errorcode[e.errno]


def guest_link_semantics():
    r = {}
    tx, rx = raw_socket(), raw_socket()
    r["baseline"] = (try_send(tx), try_recv(rx))
    h.run(["ip", "link", "set", "vcan0", "down"])
    r["down: send"] = try_send(tx)
    r["down: recv 1st, 2nd"] = (try_recv(rx), try_recv(rx))
    h.run(["ip", "link", "set", "vcan0", "up"])
    r["up again, same sockets: send, recv"] = (try_send(tx), try_recv(rx))
    h.run(["ip", "link", "del", "vcan0"])
    r["del: send"] = try_send(tx)
    r["del: recv 1st, 2nd"] = (try_recv(rx), try_recv(rx))
    try:
        raw_socket()
        r["del: bind new socket"] = "ok"
    except OSError as e:
        r["del: bind new socket"] = errno.errorcode[e.errno]
    h.run(["ip", "link", "add", "dev", "vcan0", "type", "vcan"])
    h.run(["ip", "link", "set", "vcan0", "up"])
    r["re-added, old sockets: send, recv"] = (try_send(tx), try_recv(rx))
    tx.bind(("vcan0",))
    rx.bind(("vcan0",))
    fresh = raw_socket()
    r["old sockets re-bound: send 1st, 2nd"] = (try_send(tx), try_send(tx))
    r["old rx re-bound, frame from a new socket"] = (try_send(fresh, 0x20), try_recv(rx))
    rx.setsockopt(socket.SOL_CAN_RAW, socket.CAN_RAW_FILTER, struct.pack("=II", 0, 0))
    r["old rx re-bound + CAN_RAW_FILTER set again"] = (try_send(fresh, 0x30), try_recv(rx))
    for s in (tx, rx, fresh):
        s.close()
    return r


def flood(n=2000, **kw):
    s = raw_socket(**kw)
    c = collections.Counter()
    for _ in range(n):
        c[try_send(s, 0x100)] += 1
    s.close()
    return dict(c)


def guest_enobufs():
    r = {"no qdisc (vcan default noqueue), 2000 writes": flood()}
    h.run(["ip", "link", "set", "vcan0", "txqueuelen", "10"])
    cmd = "tc qdisc add dev vcan0 root tbf rate 100kbit burst 1600 limit 160"
    h.run(cmd.split())
    r["qdisc"] = cmd
    r["tbf, non-blocking socket"] = flood()
    time.sleep(1)
    r["tbf, blocking socket"] = flood(blocking=True)
    time.sleep(1)
    r["tbf, SO_SNDBUF=0 non-blocking"] = flood(sndbuf=0)
    time.sleep(1)
    p = h.run(["cangen", "vcan0", "-g", "0", "-n", "500"], check=False)
    r["cangen -g 0 -n 500"] = f"exit {p.returncode}: {p.stderr.strip()}"
    time.sleep(1)
    p = h.run(["cangen", "vcan0", "-g", "0", "-n", "500", "-i"], check=False)
    r["cangen -g 0 -n 500 -i"] = f"exit {p.returncode}"
    stats = h.run(["tc", "-s", "qdisc", "show", "dev", "vcan0"]).stdout
    r["tc -s"] = " ".join(stats.split())
    h.run(["tc", "qdisc", "del", "dev", "vcan0", "root"])
    h.run(["ip", "link", "set", "vcan0", "txqueuelen", "1000"])
    r["after tc qdisc del"] = flood()
    return r


def guest_can_utils(logdir):
    with h.Candump(logdir, "vcan0") as dump, h.FrameCollector("vcan0") as rx:
        h.cansend("vcan0", "123#DEADBEEF")
        h.run(["cangen", "vcan0", "-g", "1", "-n", "100", "-I", "200", "-L", "8"])
        msgs = rx.wait_count(101, timeout=10)
        h.wait_until(lambda: len(dump.output().splitlines()) >= 101, 5, "candump 101 lines")
        frames = dump.stop_and_parse()
    same = all(abs(f.timestamp - m.timestamp) < 2e-6 for f, m in zip(frames, msgs))
    return {
        "candump -L lines": len(frames),
        "python-can frames": len(msgs),
        "first line": frames[0].candump(),
        "candump and python-can stamps equal (<2 us)": same,
        "python-can timestamp - time.time() at check (s)": round(msgs[-1].timestamp - time.time(), 4),
    }


def guest_signals(logdir):
    r = {}
    for what, argv, sig in (("sleep SIGTERM", ["sleep", "100"], signal.SIGTERM),
                            ("sleep SIGKILL", ["sleep", "100"], signal.SIGKILL),
                            ("candump SIGTERM", ["candump", "vcan0"], signal.SIGTERM)):
        times = []
        for _ in range(5):
            with h.Process(argv, logdir, name="sig") as p:
                time.sleep(0.3)
                rc, dt = p.stop(sig)
                times.append(dt * 1e3)
        r[what + " -> exit (ms, 5 runs)"] = {"min": round(min(times), 1),
                                             "max": round(max(times), 1), "rc": rc}
    return r


def timer_run(sender, logdir, period_us, count, can_id, tag):
    """One periodic sender run measured with candump -L; returns the statistics."""
    with h.Candump(logdir, "vcan0", extra=[], name=f"candump-{tag}") as dump:
        p = h.run([sender, "--period-us", str(period_us), "--count", str(count),
                   "--id", hex(can_id)], timeout=count * period_us / 1e6 * 20 + 30, check=False)
        time.sleep(0.3)
        frames = [f for f in dump.stop_and_parse() if f.can_id == can_id]
    st = h.period_stats([f.timestamp for f in frames], period_us / 1e6)
    return {"sender": json.loads(p.stdout), "frames": len(frames),
            "candump": st.describe(period_us / 1e6)}


def bcm_run(logdir, period_s, duration_s, can_id, tag):
    """The kernel's CAN_BCM cyclic sender (python-can send_periodic) measured with candump."""
    import can
    with h.Candump(logdir, "vcan0", name=f"candump-{tag}") as dump:
        with can.Bus(interface="socketcan", channel="vcan0") as bus:
            task = bus.send_periodic(can.Message(arbitration_id=can_id, data=b"\0" * 8,
                                                 is_extended_id=False), period_s)
            time.sleep(duration_s)
            task.stop()
        time.sleep(0.3)
        frames = [f for f in dump.stop_and_parse() if f.can_id == can_id]
    st = h.period_stats([f.timestamp for f in frames], period_s)
    return {"frames": len(frames), "expected": int(duration_s / period_s),
            "candump": st.describe(period_s)}


def guest_timers(sender, logdir):
    return {
        "timerfd 1 ms x 3000": timer_run(sender, logdir, 1000, 3000, 0x101, "t1ms"),
        "timerfd 10 ms x 500": timer_run(sender, logdir, 10000, 500, 0x10A, "t10ms"),
        "CAN_BCM 1 ms for 3 s": bcm_run(logdir, 0.001, 3.0, 0x201, "b1ms"),
        "CAN_BCM 10 ms for 5 s": bcm_run(logdir, 0.010, 5.0, 0x20A, "b10ms"),
    }


def guest_main(args):
    logdir = h.log_dir_for("measure_facts_" + args.guest)
    h.require_vcan("vcan0")
    out = {"mode": h.vcan_mode(), "loadavg at start": os.getloadavg()[0]}
    if args.guest in ("all", "basic"):
        out["syscall cost (us, getppid)"] = round(syscall_cost_us(), 2)
        out["can-utils and python-can"] = guest_can_utils(logdir)
        out["signals"] = guest_signals(logdir)
        out["link down/up/del (CAN_RAW)"] = guest_link_semantics()
        out["ENOBUFS"] = guest_enobufs()
    if args.guest in ("all", "timers"):
        out["timers"] = guest_timers(args.sender, logdir)
    out["loadavg at end"] = os.getloadavg()[0]
    print(json.dumps(out))


# ------------------------------------------------------------------------------------------
# Host side


def time_runs(argv, n):
    times, phases = [], []
    for _ in range(n):
        t = time.monotonic()
        p = subprocess.run([RUNNER, "-v", "--", *argv], capture_output=True, text=True)
        times.append(time.monotonic() - t)
        if p.returncode != 0:
            raise SystemExit(f"{argv} failed: {p.stderr}")
        m = re.search(r"guest uptime: init ([\d.]+) s, command start ([\d.]+) s, power-off ([\d.]+)",
                      p.stderr)
        if m:
            phases.append(tuple(float(x) for x in m.groups()))
    r = {"runs": n, "wall s min/median/max": [round(min(times), 2),
                                               round(statistics.median(times), 2),
                                               round(max(times), 2)]}
    if phases:
        r["guest uptime at init / command / power-off (median)"] = [
            round(statistics.median(p[i] for p in phases), 2) for i in range(3)]
    return r


CLOCK_PROBE = r"""
import os, sys, time
d, n = sys.argv[1], int(sys.argv[2])
seen = set()
while len(seen) < n:
    for name in os.listdir(d):
        if name.startswith("h") and name not in seen:
            t = time.time()
            seen.add(name)
            print("seen", open(os.path.join(d, name)).read(), t, flush=True)
    print("now", time.time(), flush=True)
    time.sleep(0.002)
"""


def clock_offset(n=20):
    """Guest CLOCK_REALTIME minus the host's, bounded from both directions:
    host -> guest: the host writes its time into a new file, the guest notices it (polling);
    guest -> host: the guest prints its time, the host reads it from vcan-run's stdout.
    offset <= min(guest_seen - host_written) and offset >= -min(host_read - guest_printed)."""
    d = h.log_dir_for("measure_facts_clock")
    p = subprocess.Popen([RUNNER, "--", sys.executable, "-c", CLOCK_PROBE, str(d), str(n)],
                         stdout=subprocess.PIPE, text=True)
    ahead, behind = [], []
    started = False

    def writer():
        for i in range(n):
            (d / f"t{i}").write_text(repr(time.time()))
            (d / f"t{i}").rename(d / f"h{i}")  # appears atomically, with the time inside
            time.sleep(0.3)

    w = threading.Thread(target=writer)
    for line in p.stdout:
        rx = time.time()
        parts = line.split()
        if parts[0] == "now":
            behind.append(rx - float(parts[1]))
            if not started:
                started = True
                w.start()
        elif parts[0] == "seen":
            ahead.append(float(parts[2]) - float(parts[1]))
    p.wait()
    w.join()
    hi, lo = min(ahead), -min(behind)
    return {"host->guest samples": len(ahead), "guest->host samples": len(behind),
            "guest - host (ms) is within": [round(lo * 1e3, 2), round(hi * 1e3, 2)],
            "host->guest latency min/median (ms)": [round(min(ahead) * 1e3, 2),
                                                    round(statistics.median(ahead) * 1e3, 2)],
            "guest->host (stdout) latency min/median (ms)": [round(min(behind) * 1e3, 2),
                                                             round(statistics.median(behind) * 1e3, 2)]}


def guest_json(args, part, busy=False):
    hog = None
    if busy:  # one busy loop on the host: the "other core" of a 2-core machine is taken
        hog = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        p = subprocess.run([RUNNER, "--timeout", "600", "--", sys.executable, __file__, "--guest",
                            part, "--sender", args.sender], capture_output=True, text=True)
    finally:
        if hog:
            hog.kill()
            hog.wait()
    if p.returncode != 0:
        raise SystemExit(f"guest part {part} failed ({p.returncode}):\n{p.stdout}\n{p.stderr}")
    return json.loads(p.stdout.strip().splitlines()[-1])


def host_main(args):
    out = {
        "host": {"nproc": os.cpu_count(), "loadavg 1/5/15": os.getloadavg(),
                 "kernel": os.uname().release, "syscall cost (us, getppid)": round(syscall_cost_us(), 2)},
        "vcan-run -- true": time_runs(["true"], args.runs),
        "vcan-run -- python3 -c 'import can'": time_runs([sys.executable, "-c", "import can"], 3),
        "clock": clock_offset(),
        "guest": guest_json(args, "basic"),
        "timers alone": guest_json(args, "timers"),
        "timers with a busy loop on the host": guest_json(args, "timers", busy=True),
    }
    out["host"]["loadavg at end"] = os.getloadavg()
    text = json.dumps(out, indent=1)
    print(text)
    if args.json:
        Path(args.json).write_text(text + "\n")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build-dir", default="build-vcan")
    ap.add_argument("--sender", help="agw_vcan_periodic_sender (default: in --build-dir)")
    ap.add_argument("--guest", choices=["all", "basic", "timers"], help=argparse.SUPPRESS)
    ap.add_argument("--runs", type=int, default=8)
    ap.add_argument("--json")
    args = ap.parse_args()
    if not args.sender:
        args.sender = str(Path(args.build_dir).resolve() / "vcan_tests" / "agw_vcan_periodic_sender")
    if args.guest:
        guest_main(args)
    else:
        os.environ.setdefault("AGW_BINARY_DIR", str(Path(args.build_dir).resolve()))
        host_main(args)


if __name__ == "__main__":
    main()
