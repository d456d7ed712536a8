#!/usr/bin/python3
"""The end-to-end benchmark of issue 5 (run by scripts/bench-vcan inside scripts/vcan-run).

1. Latency, sample time → kernel receive timestamp at a second socket, AngleData at 1 kHz
   (frames.angle_data_cycle_ms = 1), over --frames frames, next to a bare timerfd + CAN_RAW
   sender (agw_vcan_periodic_sender --stamp deadline: its scheduled time is the analogue of a
   sample's due time) over as many frames, in alternating blocks of the same run so that both
   see the same machine. The gateway's sample time comes from its timing record
   (timing.record_file: sample CLOCK_MONOTONIC, send CLOCK_MONOTONIC/CLOCK_REALTIME); the
   receiver is agw_vcan_rx_stamps (SO_TIMESTAMPNS). All clocks are the same kernel's.
2. Highest sustained AngleData rate: cycle times 10, 5, 2, 1 ms for --rate-seconds each; loss
   (sent by the gateway's record but not received, or refused by the socket) and late frames
   (an inter-arrival gap over two periods: a frame more than one period late), and CPU time per
   frame (/proc/PID/stat utime+stime over the steady window).
Prints a table and writes --json.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import platform
import signal
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import gateway_harness as g  # noqa: E402
import vcan_harness as h  # noqa: E402


def pct(v, p):
    v = sorted(v)
    return v[min(len(v) - 1, int(round(p * (len(v) - 1))))] if v else float("nan")


def cpu_s(pid: int) -> float:
    f = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(f[11]) + int(f[12])) / os.sysconf("SC_CLK_TCK")


class Receiver:
    """agw_vcan_rx_stamps in the background."""

    def __init__(self, log: Path, name: str, ids: list[int], max_frames: int):
        self.path = log / f"{name}.rx.csv"
        self.proc = subprocess.Popen(
            [str(g.build_tool("vcan_tests/agw_vcan_rx_stamps", "agw_vcan_rx_stamps")), "vcan0",
             str(self.path), str(max_frames), *[f"{i:X}" for i in ids]],
            stdout=subprocess.PIPE, text=True, preexec_fn=h.restore_priority)
        line = self.proc.stdout.readline()
        if line.strip() != "ready":
            raise RuntimeError(f"agw_vcan_rx_stamps: {line!r}")

    def stop(self) -> tuple[list[tuple[int, int, bytes]], dict]:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
        out = self.proc.stdout.read()
        self.proc.wait(30)
        summary = json.loads(out.strip().splitlines()[-1])
        rows = []
        with open(self.path) as f:
            for r in csv.DictReader(f):
                rows.append((int(r["id"], 16), int(r["ts_ns"]), bytes.fromhex(r["data"])))
        return rows, summary


def sender_block(log: Path, n: int, period_us: int, k: int) -> dict:
    rx = Receiver(log, f"sender-{k}", [0x123], n + 10)
    t = time.time()
    p = subprocess.Popen([str(g.build_tool("vcan_tests/agw_vcan_periodic_sender",
                                           "agw_vcan_periodic_sender")),
                          "--iface", "vcan0", "--id", "0x123", "--period-us", str(period_us),
                          "--count", str(n), "--stamp", "deadline"],
                         stdout=subprocess.PIPE, text=True, preexec_fn=h.restore_priority)
    c0 = None
    time.sleep(0.3)
    if p.poll() is None:
        c0, tc0 = cpu_s(p.pid), time.time()
    # Read the summary, but measure CPU just before it ends: poll until nearly done.
    while p.poll() is None and time.time() - t < n * period_us * 1e-6 - 0.2:
        time.sleep(0.1)
    c1 = cpu_s(p.pid) if p.poll() is None else None
    tc1 = time.time()
    out, _ = p.communicate(timeout=60)
    time.sleep(0.05)
    rows, summary = rx.stop()
    lat = []
    for _, ts, data in rows:
        ts_us = ts // 1000
        low = int.from_bytes(data[4:8], "little")
        stamp_us = ts_us - ((ts_us - low) % (1 << 32))
        lat.append((ts - stamp_us * 1000) / 1e3)  # µs (the stamp has µs resolution)
    info = json.loads(out.strip().splitlines()[-1])
    frames_cpu = (tc1 - tc0) / (period_us * 1e-6) if c0 is not None and c1 is not None else 0
    return dict(latency_us=lat, received=len(rows), sent=info["sent"], missed=info["missed_periods"],
                cpu_per_frame_us=(c1 - c0) / frames_cpu * 1e6 if frames_cpu else float("nan"),
                rx=summary)


def gateway_block(log: Path, n: int, cycle_ms: int, k: int, settle_s: float = 0.5) -> dict:
    """A gateway run sending about n AngleData frames after `settle_s` of warm-up."""
    rx = Receiver(log, f"gateway-{k}", [0x190], n + int((settle_s + 30) * 1000 / cycle_ms))
    scenario = log / "bench.scenario.toml"
    scenario.write_text(g.scenario_toml({"base": "app-note", "name": "bench", "motion": {
        "segments": [{"type": "constant", "duration_s": 1e5, "speed_dps": 360.0}]}}))
    gw = g.Gateway(log, f"bench-gw-{k}", settings={
        "sim": {"scenario": str(scenario)}, "frames": {"angle_data_cycle_ms": cycle_ms},
        "log": {"level": "notice"}, "timing": {"record_capacity": n + 100000}})
    try:
        # Started when its first frame is in: the receiver's file is written at the end only, so
        # wait for the gateway's start line, then the warm-up.
        h.wait_until(lambda: "running:" in gw.log() or not gw.alive(), 60, "the gateway to start")
        assert gw.alive(), gw.log()
        time.sleep(1.0 + settle_s)
        c0, t0 = cpu_s(gw.pid), time.time()
        time.sleep(n * cycle_ms / 1000.0)
        c1, t1 = cpu_s(gw.pid), time.time()
        rc, _ = gw.stop()
        assert rc == 0, gw.log()
        records = gw.records()
        log_text = gw.log()
    finally:
        gw.close()
    rows, summary = rx.stop()
    frames = [g.AngleFrame(rx_ts=ts / 1e9, alive=data[1] & 0x0F, status="", angle=None, turns=0,
                           velocity=0.0, security_disabled=0) for _, ts, data in rows]
    g.pair_with_records(frames, records)
    window = [(f, ts) for f, (_, ts, _) in zip(frames, rows) if t0 <= ts / 1e9 <= t1]
    lat = [(ts - f.record.sample_real_ns) / 1e3 for f, ts in window
           if f.record is not None and f.record.sample_mono_ns > 0]
    internal = [(f.record.send_real_ns - f.record.sample_real_ns) / 1e3 for f, _ in window
                if f.record is not None and f.record.sample_mono_ns > 0]
    wire = [(ts - f.record.send_real_ns) / 1e3 for f, ts in window if f.record is not None]
    sent = [r for r in records if t0 <= r.send_real_ns / 1e9 <= t1]
    ts_list = [ts / 1e9 for _, ts in window]
    gaps = [b - a for a, b in zip(ts_list, ts_list[1:])]
    period = cycle_ms / 1000.0
    late_lines = [l for l in log_text.splitlines() if "late" in l]
    return dict(latency_us=lat, internal_us=internal, wire_us=wire, received=len(window),
                sent_ok=sum(1 for r in sent if r.result == 0),
                send_failed=sum(1 for r in sent if r.result != 0),
                late=sum(1 for d in gaps if d > 2 * period),
                gap_p99_dev_ms=pct([abs(d - period) * 1e3 for d in gaps], 0.99),
                gap_max_ms=max(gaps) * 1e3 if gaps else float("nan"),
                cpu_per_frame_us=(c1 - c0) / max(1, len(window)) * 1e6,
                cpu_share=(c1 - c0) / (t1 - t0), rx=summary, gateway_late_log=late_lines[-3:])


def fmt(v):
    return f"{pct(v, 0.5):8.1f} {pct(v, 0.99):8.1f} {max(v):9.1f}" if v else "       -        -         -"


def environment() -> dict:
    cpu = "?"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith(("model name", "cpu model")):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return dict(mode=os.environ.get("AGW_VCAN_MODE", "?"), kernel=platform.release(),
                guest_cpu=cpu, host_load_at_boot=g.host_load(),
                host_cpu=os.environ.get("AGW_BENCH_HOST_CPU", ""),
                host_kernel=os.environ.get("AGW_BENCH_HOST_KERNEL", ""))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=100000)
    ap.add_argument("--blocks", type=int, default=10)
    ap.add_argument("--rates", default="10,5,2,1", help="AngleData cycle times (ms) to try")
    ap.add_argument("--rate-seconds", type=float, default=10.0)
    ap.add_argument("--json", default="")
    a = ap.parse_args()
    h.require_vcan("vcan0")
    h.lower_priority()  # this process observes; the programs measured run at the original nice
    log = h.log_dir_for("bench_vcan")
    env = environment()
    print(f"environment: {json.dumps(env)}", flush=True)

    per_block = max(1, a.frames // a.blocks)
    sender, gateway = [], []
    for k in range(a.blocks):
        sender.append(sender_block(log, per_block, 1000, k))
        gateway.append(gateway_block(log, per_block, 1, k))
        print(f"  block {k + 1}/{a.blocks}: sender {sender[-1]['received']} frames, gateway "
              f"{gateway[-1]['received']} frames", flush=True)
    s_lat = [x for b in sender for x in b["latency_us"]]
    g_lat = [x for b in gateway for x in b["latency_us"]]
    g_int = [x for b in gateway for x in b["internal_us"]]
    g_wire = [x for b in gateway for x in b["wire_us"]]
    print(f"\nLatency at 1 kHz, µs ({len(g_lat)} gateway frames, {len(s_lat)} sender frames; "
          f"{a.blocks} alternating blocks)")
    print(f"{'':44} {'p50':>8} {'p99':>8} {'max':>9}")
    print(f"{'bare sender: deadline → receive stamp':44} {fmt(s_lat)}")
    print(f"{'angle-gateway: sample due → receive stamp':44} {fmt(g_lat)}")
    print(f"{'  of which sample due → send() (record)':44} {fmt(g_int)}")
    print(f"{'  of which send() → receive stamp':44} {fmt(g_wire)}")
    if s_lat and g_lat:
        print(f"ratio gateway / sender: p50 {pct(g_lat, .5) / pct(s_lat, .5):.2f}, p99 "
              f"{pct(g_lat, .99) / pct(s_lat, .99):.2f}")
    s_cpu = statistics.median(b["cpu_per_frame_us"] for b in sender)
    g_cpu = statistics.median(b["cpu_per_frame_us"] for b in gateway)
    print(f"CPU per frame (median of blocks, /proc utime+stime): sender {s_cpu:.0f} µs, gateway "
          f"{g_cpu:.0f} µs (the gateway also runs its 1 kHz tick and the sensor model)")
    lost = sum(b["sent_ok"] - b["received"] for b in gateway)
    print(f"gateway frames sent but not received: {lost}; refused by the socket: "
          f"{sum(b['send_failed'] for b in gateway)}; receiver socket drops: "
          f"{sum(b['rx']['socket_drops'] for b in gateway + sender)}")

    rates = []
    print(f"\nSustained AngleData rate ({a.rate_seconds:g} s each)")
    print(f"{'cycle':>6} {'sent':>7} {'recvd':>7} {'lost':>5} {'late':>5} {'gap p99 dev':>12} "
          f"{'gap max':>8} {'CPU/frame':>10} {'CPU':>6}")
    for cycle in [int(x) for x in a.rates.split(",")]:
        n = int(a.rate_seconds * 1000 / cycle)
        b = gateway_block(log, n, cycle, 100 + cycle)
        b.pop("latency_us"), b.pop("internal_us"), b.pop("wire_us")
        b["cycle_ms"] = cycle
        b["lost"] = b["sent_ok"] - b["received"] + b["send_failed"]
        b["sustained"] = b["lost"] == 0 and b["late"] == 0
        rates.append(b)
        print(f"{cycle:>4}ms {b['sent_ok']:>7} {b['received']:>7} {b['lost']:>5} {b['late']:>5} "
              f"{b['gap_p99_dev_ms']:>10.2f}ms {b['gap_max_ms']:>6.1f}ms "
              f"{b['cpu_per_frame_us']:>8.0f}µs {b['cpu_share'] * 100:>5.1f}%", flush=True)
    ok = [b["cycle_ms"] for b in rates if b["sustained"]]
    print(f"highest sustained rate without loss or late frames: "
          f"{(1000 / min(ok)):.0f} frames/s ({min(ok)} ms)" if ok else "none of the rates sustained")
    result = dict(environment=env, latency=dict(
        sender_us=dict(p50=pct(s_lat, .5), p99=pct(s_lat, .99), max=max(s_lat) if s_lat else None, n=len(s_lat)),
        gateway_us=dict(p50=pct(g_lat, .5), p99=pct(g_lat, .99), max=max(g_lat) if g_lat else None, n=len(g_lat)),
        gateway_internal_us=dict(p50=pct(g_int, .5), p99=pct(g_int, .99), max=max(g_int) if g_int else None),
        cpu_per_frame_us=dict(sender=s_cpu, gateway=g_cpu)),
        rates=[{k: v for k, v in b.items() if k != "rx"} for b in rates])
    if a.json:
        Path(a.json).write_text(json.dumps(result, indent=1))
        print(f"\nJSON: {a.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
