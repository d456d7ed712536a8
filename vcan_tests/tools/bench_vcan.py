#!/usr/bin/python3
"""The end-to-end benchmark of angle-gateway on vcan0 against a bare periodic sender.

Run by scripts/bench-vcan on the host (--host): each run boots a user-mode Linux guest through
scripts/vcan-run and runs this file inside it (--guest), while the host samples the CPU time of
the guest's processes; then the host joins both and prints every figure over the runs with its
spread. Definitions (printed with the figures):

  latency     the deadline of the timer tick that produced the frame → the frame's kernel
              receive timestamp at a second socket (agw_vcan_rx_stamps, SO_TIMESTAMPNS), both on
              the guest's CLOCK_REALTIME. The bare sender (agw_vcan_periodic_sender, timerfd +
              CAN_RAW write) stamps its tick's deadline into the frame; the gateway's timing
              record has its tick's deadline (tick_due). Same interval on both sides.
  syscalls    counted work: each program's own count of its steady-state system calls (the
              sender's summary, the gateway's "work:" line), and strace -c -f -p attached in the
              guest for a short window (slower, but it sees every call).
  host CPU    CPU time of all the guest's processes on the host (/proc/<pid>/task/*/schedstat of
              linux.uml and its children: the guest kernel, the program, the receiver) over the
              steady part of a block, per frame received; "net" subtracts an idle guest's rate
              (the receiver alone) measured in the same run. The guest's own utime/stime is not
              used: UML charges a task the wall time during which it is current, including time
              the host did not run the guest (no steal-time accounting, 100 Hz tick sampling).
"""

from __future__ import annotations

import argparse
import bisect
import csv
import json
import os
import platform
import signal
import statistics
import subprocess
import sys
import threading
import time
from pathlib import Path

HERE = Path(__file__).resolve()
REPO = HERE.parents[2]
sys.path.insert(0, str(REPO / "vcan_tests"))
import vcan_harness as h  # noqa: E402


def summary(v) -> dict:
    return dict(n=len(v), p50=h.percentile(v, 0.5), p99=h.percentile(v, 0.99),
                max=max(v) if v else float("nan"))


# =============================================================================================
# Guest side


def guest_main(a) -> int:
    import gateway_harness as g  # canmatrix: only in the guest

    h.require_vcan("vcan0")
    h.lower_priority()  # this process observes; the programs measured run at the original nice
    log = h.log_dir_for(f"bench_vcan_run{a.run}_{'rt' if a.realtime else 'normal'}")
    out = dict(run=a.run, realtime=a.realtime, blocks=[], rates=[], strace={}, probes=[])
    prio = int(g.DEPLOYED_PROCESS.get("sched_priority", 0)) if a.realtime else 0
    process = g.process_settings(a.realtime)

    # Clock probes: the host reads each file's mtime (its own clock) to map guest times.
    probe_dir = Path(a.probe_dir)
    for k in range(5):
        t = time.time()
        (probe_dir / f"probe-{a.run}-{int(a.realtime)}-{k}").write_text(repr(t))
        out["probes"].append(t)
        time.sleep(0.05)

    class Receiver:
        def __init__(self, name: str, ids: list[int], max_frames: int):
            self.path = log / f"{name}.rx.csv"
            self.proc = subprocess.Popen(
                [str(g.build_tool("vcan_tests/agw_vcan_rx_stamps", "agw_vcan_rx_stamps")), "vcan0",
                 str(self.path), str(max_frames), *[f"{i:X}" for i in ids]],
                stdout=subprocess.PIPE, text=True, preexec_fn=h.restore_priority)
            line = self.proc.stdout.readline()
            if line.strip() != "ready":
                raise RuntimeError(f"agw_vcan_rx_stamps: {line!r}")

        def stop(self):
            if self.proc.poll() is None:
                self.proc.send_signal(signal.SIGTERM)
            rest = self.proc.stdout.read()
            self.proc.wait(60)
            info = json.loads(rest.strip().splitlines()[-1])
            with open(self.path) as f:
                rows = [(int(r["id"], 16), int(r["ts_ns"]), bytes.fromhex(r["data"]))
                        for r in csv.DictReader(f)]
            return rows, info

    sender_bin = str(g.build_tool("vcan_tests/agw_vcan_periodic_sender", "agw_vcan_periodic_sender"))

    def sender_argv(n, period_us):
        argv = [sender_bin, "--iface", "vcan0", "--id", "0x123", "--period-us", str(period_us),
                "--count", str(n), "--stamp", "deadline"]
        return argv + (["--sched-fifo", str(prio)] if prio else [])

    def steady_per_tick(text: str) -> float:
        """System calls per tick by the gateway's own counters (its status lines, every 0.5 s)
        after the first 1.5 s (the timing record's clock is calibrated after 1 s)."""
        steady = [x for x in g.work_samples(text) if x[0] >= 1500]
        return g.calls_per_tick(steady) if len(steady) >= 2 else float("nan")

    def idle_block(seconds: float) -> dict:
        rx = Receiver("idle", [0x123], 10)
        t0 = time.time()
        time.sleep(seconds)
        t1 = time.time()
        rx.stop()
        return dict(side="idle", window=[t0, t1], frames=0)

    def sender_block(n: int, period_us: int, k: int) -> dict:
        rx = Receiver(f"sender-{k}", [0x123], n + 10)
        t_start = time.time()
        p = subprocess.Popen(sender_argv(n, period_us), stdout=subprocess.PIPE, text=True,
                             preexec_fn=h.restore_priority)
        out_text, _ = p.communicate(timeout=n * period_us * 1e-6 + 120)
        time.sleep(0.05)
        rows, rx_info = rx.stop()
        info = json.loads(out_text.strip().splitlines()[-1])
        lat, ts = [], []
        for _, t_ns, data in rows:
            t_us = t_ns // 1000
            low = int.from_bytes(data[4:8], "little")
            # the low 32 bits of the deadline (µs): the nearest such time to the stamp (the
            # offset of the two clocks may put it a little after the receive stamp)
            delta = (t_us - low) % (1 << 32)
            deadline_us = t_us - (delta if delta < (1 << 31) else delta - (1 << 32))
            lat.append((t_ns - deadline_us * 1000) / 1e3)
            ts.append(t_ns / 1e9)
        # The steady window: the frames after the first 0.3 s until 0.1 s before the last.
        w0 = (ts[0] + 0.3) if ts else t_start
        w1 = (ts[-1] - 0.1) if ts else time.time()
        frames = sum(1 for t in ts if w0 <= t <= w1)
        return dict(side="sender", k=k, window=[w0, w1], frames=frames, latency_us=lat,
                    sent=info["sent"], missed=info["missed_periods"], wake_late_us=info["wake_late_us"],
                    syscalls_per_frame=info["syscalls"] / max(1, info["sent"]), policy=info["policy"],
                    received=len(rows), rx_drops=rx_info["socket_drops"])

    # At the base's own rate (10 kHz): the benchmark measures the deployed sample rate.
    scenario = g.scenario_file(log, "bench", {"segments": [
        {"type": "constant", "duration_s": 1e5, "speed_dps": 360.0}]}, sample_rate_hz=None)

    def gateway_block(n: int, cycle_ms: int, k: int, settle_s: float = 0.5, strace_s: float = 0.0) -> dict:
        rx = Receiver(f"gateway-{k}", [0x190], n + int((settle_s + 60) * 1000 / cycle_ms))
        gw = g.Gateway(log, f"bench-gw-{k}", settings={
            "sim": {"scenario": str(scenario)}, "frames": {"angle_data_cycle_ms": cycle_ms},
            "log": {"level": "info", "status_interval_ms": 500},
            "timing": {"record_capacity": n + 200000},
            "process": process})
        traced = {}
        try:
            h.wait_until(lambda: "running:" in gw.log() or not gw.alive(), 60, "the gateway to start")
            assert gw.alive(), gw.log()
            time.sleep(1.0 + settle_s)
            if strace_s > 0:
                traced = g.strace_attached(gw.pid, log, f"bench-gw-{k}", strace_s)
            else:
                time.sleep(n * cycle_ms / 1000.0)
            rc, _ = gw.stop(timeout=60)
            assert rc == 0, gw.log()
            records = gw.records()
            work = gw.work()
            log_text = gw.log()
        finally:
            gw.close()
        rows, rx_info = rx.stop()
        if strace_s > 0:
            return dict(side="gateway-strace", strace=traced)
        # Each received frame with its record (alive counter, send time before the stamp).
        angle = [g.AngleFrame(rx_ts=t_ns / 1e9, alive=data[1] & 0x0F, status="", angle=None,
                              turns=0, velocity=0.0, security_disabled=0) for _, t_ns, data in rows]
        g.pair_with_records(angle, records)
        frames = [(f.rx_ts, f.record) for f in angle if f.record is not None]
        ts = [t for t, _ in frames]
        w0 = (ts[0] + 0.5) if ts else 0.0
        w1 = (ts[-1] - 0.1) if ts else 0.0
        win = [(t, r) for t, r in frames if w0 <= t <= w1]
        lat = [(t - r.real(r.tick_due_mono_ns)) * 1e6 for t, r in win]
        period = cycle_ms / 1000.0
        gaps = [b - a for a, b in zip(ts, ts[1:])]
        win_records = [r for r in records if w0 <= r.real(r.send_mono_ns) <= w1]
        return dict(side="gateway", k=k, cycle_ms=cycle_ms, window=[w0, w1], frames=len(win),
                    latency_us=lat,
                    due_to_wake_us=[(r.wake_mono_ns - r.tick_due_mono_ns) / 1e3 for _, r in win],
                    wake_to_send_us=[(r.send_mono_ns - r.wake_mono_ns) / 1e3 for _, r in win],
                    send_to_rx_us=[(t - r.send_real_ns / 1e9) * 1e6 for t, r in win],
                    sent_ok=sum(1 for r in win_records if r.result == 0),
                    send_failed=sum(1 for r in win_records if r.result != 0),
                    late_frames=sum(1 for r in win_records if r.skipped),
                    skipped=sum(r.skipped for r in win_records),
                    lost=sum(1 for r in win_records if r.result == 0) - len(win),
                    gap_p99_dev_ms=h.percentile([abs(d - period) * 1e3 for d in gaps], 0.99),
                    gap_max_ms=max(gaps) * 1e3 if gaps else float("nan"),
                    syscalls_per_tick=steady_per_tick(log_text),
                    syscalls_per_frame=steady_per_tick(log_text) * cycle_ms, work=work,
                    rx_drops=rx_info["socket_drops"], received=len(rows))

    print(f"run {a.run} ({'real-time' if a.realtime else 'normal policy'}): guest "
          f"{platform.release()}, host load at boot {h.host_load()}", flush=True)
    out["blocks"].append(idle_block(3.0))
    per_block = max(1000, a.frames // a.blocks)
    for k in range(a.blocks):
        out["blocks"].append(sender_block(per_block, 1000, k))
        out["blocks"].append(gateway_block(per_block, 1, k))
        s, gw = out["blocks"][-2], out["blocks"][-1]
        print(f"  block {k + 1}/{a.blocks}: sender {s['frames']} frames p99 "
              f"{h.percentile(s['latency_us'], .99):.0f} µs, gateway {gw['frames']} frames p99 "
              f"{h.percentile(gw['latency_us'], .99):.0f} µs", flush=True)

    # strace: every call, over a short window (it slows the program: calls per frame hold).
    for n, name in ((a.strace_frames, "long"), (a.strace_frames // 10, "short")):
        subprocess.run(["strace", "-c", "-f", "-o", str(log / f"sender-{name}.strace"),
                        *sender_argv(n, 1000)], stdout=subprocess.DEVNULL, timeout=600,
                       preexec_fn=h.restore_priority)
    long_c = g.read_strace_counts(log / "sender-long.strace")
    short_c = g.read_strace_counts(log / "sender-short.strace")
    out["strace"]["sender"] = dict(calls=g.steady_difference(short_c, long_c),
                                   frames=a.strace_frames - a.strace_frames // 10)
    out["strace"]["gateway"] = gateway_block(0, 1, 900, strace_s=a.strace_frames / 1000.0)["strace"]

    for cycle in [int(x) for x in a.rates.split(",")]:
        n = int(a.rate_seconds * 1000 / cycle)
        b = gateway_block(n, cycle, 100 + cycle)
        for key in ("latency_us", "due_to_wake_us", "wake_to_send_us", "send_to_rx_us"):
            b[key + "_summary"] = summary(b.pop(key))
        out["rates"].append(b)
        print(f"  rate {cycle} ms: {b['sent_ok']} sent, {b['lost']} lost, {b['late_frames']} late",
              flush=True)
    out["blocks"].append(idle_block(3.0))
    Path(a.json).write_text(json.dumps(out))
    return 0


# =============================================================================================
# Host side


class HostCpu(threading.Thread):
    """Samples the CPU time (ns, schedstat) of every task below `root` every 100 ms; the total
    keeps the last value of tasks that ended."""

    def __init__(self, root: int):
        super().__init__(daemon=True)
        self.root, self.last, self.samples, self.stop_flag = root, {}, [], threading.Event()

    def descendants(self) -> list[int]:
        children: dict[int, list[int]] = {}
        for d in os.listdir("/proc"):
            if not d.isdigit():
                continue
            try:
                stat = Path(f"/proc/{d}/stat").read_text()
            except OSError:
                continue
            ppid = int(stat.rsplit(")", 1)[1].split()[1])
            children.setdefault(ppid, []).append(int(d))
        out, todo = [], [self.root]
        while todo:
            p = todo.pop()
            for c in children.get(p, []):
                out.append(c)
                todo.append(c)
        return out

    def sample(self) -> None:
        for pid in self.descendants():
            try:
                if Path(f"/proc/{pid}/comm").read_text().strip() != "linux.uml":
                    continue
                for tid in os.listdir(f"/proc/{pid}/task"):
                    ns = int(Path(f"/proc/{pid}/task/{tid}/schedstat").read_text().split()[0])
                    self.last[(pid, int(tid))] = ns
            except (OSError, ValueError):
                continue
        self.samples.append((time.time(), sum(self.last.values())))

    def run(self) -> None:
        while not self.stop_flag.is_set():
            self.sample()
            time.sleep(0.1)
        self.sample()

    def cpu_between(self, t0: float, t1: float) -> float:
        """CPU seconds between two host times (linear between samples)."""
        ts = [t for t, _ in self.samples]

        def at(t):
            i = bisect.bisect_left(ts, t)
            if i <= 0:
                return self.samples[0][1]
            if i >= len(ts):
                return self.samples[-1][1]
            (ta, a), (tb, b) = self.samples[i - 1], self.samples[i]
            return a + (b - a) * (t - ta) / (tb - ta) if tb > ta else b
        return (at(t1) - at(t0)) / 1e9


def spread(values) -> str:
    v = [x for x in values if x == x]
    if len(v) < 2:
        return "-"
    m = statistics.median(v)
    return f"±{(max(v) - min(v)) / 2 / abs(m) * 100:.0f}%" if m else "-"


def host_main(a) -> int:
    build = Path(a.build).resolve()
    logs = build / "vcan_tests" / "logs" / "bench_vcan"
    logs.mkdir(parents=True, exist_ok=True)
    modes = {"on": [True], "off": [False], "both": [True, False]}[a.realtime]
    results = {m: [] for m in modes}
    for run in range(1, a.runs + 1):
        for rt in modes:
            out = logs / f"run{run}-{'rt' if rt else 'normal'}.json"
            out.unlink(missing_ok=True)
            load = h.host_load()
            print(f"== run {run}/{a.runs}, {'real-time (as deployed)' if rt else 'normal policy'}, "
                  f"host load {load}", flush=True)
            env = dict(os.environ, AGW_BINARY_DIR=str(build), AGW_SOURCE_DIR=str(REPO),
                       PYTHONDONTWRITEBYTECODE="1")
            argv = [str(REPO / "scripts" / "vcan-run"), "--timeout", "7200"]
            if a.nice:
                argv += ["--nice", a.nice]
            argv += ["--", "/usr/bin/python3", str(HERE), "--guest", "--run", str(run),
                     "--json", str(out), "--probe-dir", str(logs), "--frames", str(a.frames),
                     "--blocks", str(a.blocks), "--rates", a.rates, "--rate-seconds",
                     str(a.rate_seconds), "--strace-frames", str(a.strace_frames)]
            if not rt:
                argv.append("--normal-policy")
            p = subprocess.Popen(argv, env=env, cwd=build)
            cpu = HostCpu(p.pid)
            cpu.start()
            rc = p.wait()
            cpu.stop_flag.set()
            cpu.join()
            if rc != 0 or not out.exists():
                print(f"bench-vcan: run {run} failed (exit {rc})", file=sys.stderr)
                return 1
            data = json.loads(out.read_text())
            offs = []
            for k, t in enumerate(data["probes"]):
                f = logs / f"probe-{run}-{int(rt)}-{k}"
                offs.append(f.stat().st_mtime_ns / 1e9 - t)
                f.unlink()
            offset = statistics.median(offs)
            idle = [b for b in data["blocks"] if b["side"] == "idle"]
            idle_rate = statistics.median(
                cpu.cpu_between(b["window"][0] + offset, b["window"][1] + offset)
                / (b["window"][1] - b["window"][0]) for b in idle)
            for b in data["blocks"] + data["rates"]:
                if b.get("frames"):
                    w = b["window"][1] - b["window"][0]
                    c = cpu.cpu_between(b["window"][0] + offset, b["window"][1] + offset)
                    b["host_cpu_per_frame_us"] = c / b["frames"] * 1e6
                    b["host_cpu_net_per_frame_us"] = (c - idle_rate * w) / b["frames"] * 1e6
                    b["host_cpu_share"] = c / w
            data["idle_cpu_share"] = idle_rate
            data["clock_offset_s"] = offset
            data["host_load_after"] = h.host_load()
            data["host_load_before"] = load
            out.write_text(json.dumps(data))
            results[rt].append(data)
    for rt in modes:
        report(results[rt], rt, a)
    if a.json:
        Path(a.json).write_text(json.dumps(
            {("realtime" if rt else "normal"): [figures(d) for d in results[rt]] for rt in modes},
            indent=1))
        print(f"\nJSON: {a.json} (every run in full: {logs})")
    return 0


def figures(data) -> dict:
    s = [b for b in data["blocks"] if b["side"] == "sender"]
    gw = [b for b in data["blocks"] if b["side"] == "gateway"]
    sl = [x for b in s for x in b["latency_us"]]
    gl = [x for b in gw for x in b["latency_us"]]
    med = lambda key, bs: statistics.median(b[key] for b in bs if key in b)
    st_s, st_g = data["strace"]["sender"], data["strace"]["gateway"]
    g_calls = sum(st_g.values())
    g_frames = st_g.get("sendto", 0) + st_g.get("sendmmsg", 0)
    f = {
        "sender latency p50 (µs)": h.percentile(sl, .5),
        "sender latency p99 (µs)": h.percentile(sl, .99),
        "gateway latency p50 (µs)": h.percentile(gl, .5),
        "gateway latency p99 (µs)": h.percentile(gl, .99),
        "latency ratio p50 (gateway/sender)": h.percentile(gl, .5) / h.percentile(sl, .5),
        "latency ratio p99 (gateway/sender)": h.percentile(gl, .99) / h.percentile(sl, .99),
        "  gateway tick due → wake p99 (µs)": h.percentile([x for b in gw for x in b["due_to_wake_us"]], .99),
        "  gateway wake → send p99 (µs)": h.percentile([x for b in gw for x in b["wake_to_send_us"]], .99),
        "  gateway send → receive p99 (µs)": h.percentile([x for b in gw for x in b["send_to_rx_us"]], .99),
        "sender syscalls per frame (own count)": med("syscalls_per_frame", s),
        "gateway syscalls per frame (own count)": med("syscalls_per_frame", gw),
        "syscall ratio (gateway/sender)": med("syscalls_per_frame", gw) / med("syscalls_per_frame", s),
        "sender syscalls per frame (strace)": sum(st_s["calls"].values()) / max(1, st_s["frames"]),
        "gateway syscalls per frame (strace)": g_calls / max(1, g_frames),
        "sender host CPU per frame (µs)": med("host_cpu_per_frame_us", s),
        "gateway host CPU per frame (µs)": med("host_cpu_per_frame_us", gw),
        "host CPU ratio (gateway/sender)": med("host_cpu_per_frame_us", gw) / med("host_cpu_per_frame_us", s),
        "sender host CPU net per frame (µs)": med("host_cpu_net_per_frame_us", s),
        "gateway host CPU net per frame (µs)": med("host_cpu_net_per_frame_us", gw),
        "host CPU net ratio (gateway/sender)": med("host_cpu_net_per_frame_us", gw) / med("host_cpu_net_per_frame_us", s),
        "idle guest host CPU share (%)": data["idle_cpu_share"] * 100,
        # The host's part of "late": periods a program in this guest could not wake for at all.
        # The bare sender is the baseline: when it misses periods too, the guest was not run.
        "1 kHz blocks: sender missed periods per 1000": per_1000(
            sum(b["missed"] for b in s), sum(b["sent"] + b["missed"] for b in s)),
        "1 kHz blocks: gateway skipped ticks per 1000": per_1000(
            sum(b["skipped"] for b in gw), sum(b["sent_ok"] + b["send_failed"] + b["skipped"] for b in gw)),
    }
    for r in data["rates"]:
        c = r["cycle_ms"]
        f[f"{c} ms: late frames"] = r["late_frames"]
        f[f"{c} ms: lost frames"] = r["lost"] + r["send_failed"]
        f[f"{c} ms: gap p99 |dev| (ms)"] = r["gap_p99_dev_ms"]
        f[f"{c} ms: syscalls per frame"] = r["syscalls_per_frame"]
        f[f"{c} ms: host CPU per frame (µs)"] = r.get("host_cpu_per_frame_us", float("nan"))
        f[f"{c} ms: host CPU share (%)"] = r.get("host_cpu_share", float("nan")) * 100
    return f


def per_1000(count: int, total: int) -> float:
    return 1000.0 * count / total if total else float("nan")


TARGETS = {
    "latency ratio p99 (gateway/sender)": (0.9, 1.3),
    "syscall ratio (gateway/sender)": (0, 3.0),
    "host CPU ratio (gateway/sender)": (0, 3.0),
    "1 ms: late frames": (0, 0),
}


def report(runs: list[dict], rt: bool, a) -> None:
    print(f"\n==== bench-vcan: {'real-time (as deployed: SCHED_FIFO, mlockall)' if rt else 'normal policy'}, "
          f"{len(runs)} runs, {a.frames} frames per side per run at 1 kHz, sim source 10 kHz")
    print(__doc__.split("Definitions (printed with the figures):")[1].rstrip())
    loads = ", ".join(f"{d['host_load_before']} → {d['host_load_after']}" for d in runs)
    print(f"  host load (1/5/15 min) before → after each run: {loads}\n")
    table = [figures(d) for d in runs]
    names = list(table[0])
    w = max(len(n) for n in names) + 2
    print(f"{'figure':{w}}" + "".join(f"{'run ' + str(i + 1):>10}" for i in range(len(runs)))
          + f"{'median':>10}{'spread':>8}  target")
    for n in names:
        vals = [t.get(n, float("nan")) for t in table]
        med = statistics.median(vals)
        tgt = ""
        if n in TARGETS:
            lo, hi = TARGETS[n]
            tgt = f"[{lo:g}, {hi:g}] {'ok' if lo <= med <= hi else 'MISSED'}"
        fmt = (lambda x: f"{x:10.2f}") if abs(med) < 100 else (lambda x: f"{x:10.0f}")
        print(f"{n:{w}}" + "".join(fmt(v) for v in vals) + fmt(med) + f"{spread(vals):>8}  {tgt}")
    print("\nspread = (max − min) / 2 / median over the runs; targets: gateway p99 within 0.9–1.3× "
          "the sender's, cost per frame ≤ 3× (syscalls, host CPU), 1 kHz without late frames, "
          "figures repeating within ±15 % (on an idle host).")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--guest", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--run", type=int, default=1, help=argparse.SUPPRESS)
    ap.add_argument("--probe-dir", default=".", help=argparse.SUPPRESS)
    ap.add_argument("--normal-policy", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--build", default=str(REPO / "build"))
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--realtime", choices=("on", "off", "both"), default="on")
    ap.add_argument("--nice", default="-19")
    ap.add_argument("--frames", type=int, default=100000)
    ap.add_argument("--blocks", type=int, default=10)
    ap.add_argument("--rates", default="10,5,2,1")
    ap.add_argument("--rate-seconds", type=float, default=10.0)
    ap.add_argument("--strace-frames", type=int, default=2000)
    ap.add_argument("--json", default="")
    a = ap.parse_args()
    if a.guest:
        a.realtime = not a.normal_policy
        return guest_main(a)
    return host_main(a)


if __name__ == "__main__":
    sys.exit(main())
