"""Faults. `ip link set vcan0 down`/`up` (and `ip link del`/`add`) while the
gateway runs; a saturated TX queue (tc tbf qdisc + small txqueuelen + a cangen flood) →
Diagnostics.TxOverflow, no crash, recovery; simulated sensor faults on a schedule → the matching
Diagnostics flag within one Diagnostics cycle and Status DEGRADED/FAULT; SIGTERM → exit 0 within
100 ms. (SIGKILL during SAVE: test_kill_save.py.) Run through scripts/vcan-run (CTest:
vcan_e2e_faults); needs CAP_NET_ADMIN on vcan0 (guest root in UML)."""

import os
import signal
import statistics
import time
from pathlib import Path

import pytest

import gateway_harness as g
import vcan_harness as h

DB = g.dbc()
ANGLE, DIAG = DB.id("AngleData"), DB.id("Diagnostics")
ANGLE_S, DIAG_S = DB.cycle_s("AngleData"), DB.cycle_s("Diagnostics")
HOLD = {"start_deg": 0.0, "segments": [{"type": "hold", "duration_s": 1e6}]}
TURNING = {"start_deg": 0.0, "segments": [{"type": "constant", "duration_s": 1e6, "speed_dps": 360.0}]}


@pytest.fixture(scope="module")
def log():
    h.require_vcan("vcan0")
    if os.environ.get("AGW_VCAN_NET_ADMIN", "1") != "1":
        pytest.fail("these tests change vcan0 (ip link, tc) and need CAP_NET_ADMIN: run them "
                    "through scripts/vcan-run in uml mode, or as root on a host with vcan")
    return h.log_dir_for("test_faults")


@pytest.fixture(scope="module")
def reference(log):
    """A reference sender beside every gateway of the module (vcan1, untouched by the faults):
    wall-clock reactions are the gateway's only as far as the guest was scheduled."""
    with g.ReferenceSender(log) as ref:
        yield ref


def angle_times(rx, since=0):
    return [m.timestamp for m in rx.messages(lambda m: m.arbitration_id == ANGLE, since)]


def diag_values(rx, since=0):
    return [(m, DB.decode(DIAG, m.data)) for m in rx.messages(lambda m: m.arbitration_id == DIAG, since)]


def ip(*args):
    h.run(["ip", *args])


# ---------------------------------------------------------------------------------------------


def test_link_down_and_up_while_running(log, reference):
    with h.FrameCollector("vcan0") as rx, g.Gateway(
            log, "link", settings={"sim": {"scenario": str(g.scenario_file(log, "link", TURNING))}},
            timing=False) as gw:
        gw.wait_first_frame(rx)
        time.sleep(1.0)
        results = []
        for cycle in range(3):
            ip("link", "set", "dev", "vcan0", "down")
            t_down = time.time()
            time.sleep(1.0)
            mark = rx.mark()
            t0 = time.time()
            ip("link", "set", "dev", "vcan0", "up")
            t_up = time.time()
            first = rx.wait_for(lambda m: m.arbitration_id == ANGLE, timeout=h.OBSERVER_WAIT_S, since=mark,
                                what="AngleData after ip link set up")
            during = [t for t in angle_times(rx) if t_down + 0.05 < t < t0]
            results.append((first.timestamp - t_up, first.timestamp - t0, len(during),
                            reference.stalls().excuse(t_up, first.timestamp)))
            assert gw.alive(), f"the gateway died with the link down:\n{gw.log()}"
            # Flowing again (the cycle itself is judged by test_cyclic): ≥ 80 % of the frames in
            # the second after resuming (by their stamps, once this observer has seen that second;
            # deadlines the host made the gateway skip excepted).
            rx.wait_for(lambda m: m.arbitration_id == ANGLE and m.timestamp > first.timestamp + 1.0,
                        timeout=h.OBSERVER_WAIT_S, since=mark, what="the second after up")
            flowing = [t for t in angle_times(rx, mark) if first.timestamp <= t <= first.timestamp + 1.0]
            _, excused = g.gaps_not_excused(flowing, 3 * ANGLE_S, reference)
            host_skips = g.periods_skipped(excused, ANGLE_S)
            n = len(flowing) - 1
            assert n >= 0.8 / ANGLE_S - host_skips, (
                f"cycle {cycle}: only {n} AngleData frames in the second after up ({host_skips} "
                f"deadlines skipped for host stalls)")
        g.report(log, "link down 1 s / up: AngleData resumed "
                 + ", ".join(f"{a * 1e3:.1f} ms after `ip link set up` returned ({b * 1e3:.1f} ms "
                             f"after it started; host accounts for {x * 1e3:.1f} ms)"
                             for a, b, _, x in results)
                 + f"; frames while down: {[c for _, _, c, _ in results]}; python-can receive "
                   f"errors: {len(rx.errors)}")
        # Resumed within 1 s of the link coming up (the requirement), every time — plus what
        # the reference sender shows the host did not run the guest meanwhile.
        assert all(a <= 1.0 + x for a, _, _, x in results), results
        assert all(c == 0 for _, _, c, _ in results), "AngleData received while the link was down?"
        rc, _ = gw.stop()
        assert rc == 0, gw.log()


def test_interface_deleted_and_added_again(log, reference):
    # A removed interface: the gateway keeps running and re-binds (a fresh socket) when the
    # interface is back.
    gw = g.Gateway(log, "relink", settings={"sim": {"scenario": str(g.scenario_file(log, "relink", TURNING))}},
                   timing=False)
    try:
        with h.FrameCollector("vcan0") as rx:
            gw.wait_first_frame(rx)
        ip("link", "del", "dev", "vcan0")
        time.sleep(1.0)
        assert gw.alive(), f"the gateway died when vcan0 was deleted:\n{gw.log()}"
        ip("link", "add", "dev", "vcan0", "type", "vcan")
        ip("link", "set", "dev", "vcan0", "up")
        t_up = time.time()
        with h.FrameCollector("vcan0") as rx:
            first = rx.wait_for(lambda m: m.arbitration_id == ANGLE, timeout=h.OBSERVER_WAIT_S,
                                what="AngleData after vcan0 was re-created")
            # Commands work on the new interface too (receive filter set again).
            r = g.CalClient(rx, gw.secret).command("READ_PARAMETER", ParameterIndex="CAL_VALID")
            assert r.result == "ACK"
        host = reference.stalls().excuse(t_up, first.timestamp)
        g.report(log, f"vcan0 deleted 1 s, re-created: AngleData after {(first.timestamp - t_up) * 1e3:.0f} ms "
                 f"(host accounts for {host * 1e3:.1f} ms)")
        # The gateway checks the link on netlink events and once a second: ≤ 1 s + a tick
        # (+ what the host did not run the guest meanwhile).
        assert first.timestamp - t_up <= 1.5 + host
        rc, _ = gw.stop()
        assert rc == 0, gw.log()
    finally:
        gw.close()
        if not h.iface_exists("vcan0"):
            h.run(["ip", "link", "add", "dev", "vcan0", "type", "vcan"], check=False)
        h.run(["ip", "link", "set", "dev", "vcan0", "up"], check=False)


def test_saturated_tx_queue_sets_tx_overflow_and_recovers(log, reference):
    with h.FrameCollector("vcan0") as rx, g.Gateway(
            log, "txq", settings={"sim": {"scenario": str(g.scenario_file(log, "txq", TURNING))},
                                  "log": {"status_interval_ms": 200}},
            timing=False) as gw:
        gw.wait_first_frame(rx)
        time.sleep(1.0)
        n0 = len(g.work_samples(gw.log()))
        time.sleep(2.0)
        normal = g.work_samples(gw.log())[n0:]
        before = [v["TxOverflow"] for _, v in diag_values(rx)]
        assert before and not any(before), "TxOverflow set before the flood"
        # vcan never blocks by itself (noqueue): a token bucket of ~780 frames/s (16-byte skbs)
        # and a 10-frame queue, flooded by cangen (at the observers' nice value; -x: no local
        # loopback, so the receivers here do not drown in the flood).
        qlen = Path("/sys/class/net/vcan0/tx_queue_len").read_text().strip()
        ip("link", "set", "dev", "vcan0", "txqueuelen", "10")
        h.run(["tc", "qdisc", "add", "dev", "vcan0", "root", "tbf", "rate", "100kbit", "burst",
               "1600", "limit", "160"])
        try:
            mark = rx.mark()
            flood = h.Process(["cangen", "vcan0", "-g", "0", "-i", "-x", "-I", "7FF", "-L", "8"],
                              log, name="cangen", observer=True)
            time.sleep(0.3)
            n1 = len(g.work_samples(gw.log()))
            time.sleep(2.0)
            flooded = g.work_samples(gw.log())[n1:]
            flood.stop(signal.SIGINT)
            t_end = time.time()
            assert gw.alive(), f"the gateway died under the flood:\n{gw.log()}"
        finally:
            h.run(["tc", "qdisc", "del", "dev", "vcan0", "root"], check=False)
            h.run(["ip", "link", "set", "dev", "vcan0", "txqueuelen", qlen], check=False)
        # 1.5 s after the flood by the frames' stamps (this observer may run late).
        rx.wait_for(lambda m: m.arbitration_id == DIAG and m.timestamp > t_end + 1.5,
                    timeout=h.OBSERVER_WAIT_S, since=mark, what="Diagnostics 1.5 s after the flood")
        after = [(m.timestamp, v["TxOverflow"]) for m, v in diag_values(rx) if m.timestamp > t_end]
        during = [(m, v) for m, v in diag_values(rx, mark) if m.timestamp <= t_end]
        angle_during = len([t for t in angle_times(rx, mark) if t <= t_end])
        # During the flood, or the first frame after it (it reports its whole period's drops).
        flagged = [m.timestamp for m, v in during if v["TxOverflow"]] + [t for t, f in after[:1] if f]
        assert len(normal) >= 3 and len(flooded) >= 3, (normal, flooded, gw.log()[-2000:])
        work_normal, work_flood = g.calls_per_tick(normal), g.calls_per_tick(flooded)
        g.report(log, f"TX flood 2 s: {len(during)} Diagnostics and {angle_during} AngleData frames "
                 f"got through, {len(flagged)} Diagnostics with TxOverflow=1; after: "
                 f"{[f for _, f in after]}; gateway work (its own system-call counters) "
                 f"{work_normal:.3f} per tick normally, {work_flood:.3f} under the flood")
        assert flagged, "no Diagnostics frame with TxOverflow = 1 during/after the flood"
        # Recovery: the flag clears (at most the first frame after the flood still reports the
        # drops of its own period) and the frames flow at their cycle again.
        assert after and after[-1][1] == 0 and sum(f for _, f in after) <= 1, after
        # (over the frames' own stamps: this observer may run late; deadlines the host made the
        # gateway skip — gaps over 3 periods it accounts for — excepted)
        recent = [t for t in angle_times(rx) if t > t_end + 0.5]
        _, excused = g.gaps_not_excused(recent, 3 * ANGLE_S, reference)
        host_skips = g.periods_skipped(excused, ANGLE_S)
        assert len(recent) >= 0.8 * (recent[-1] - t_end - 0.5) / ANGLE_S - host_skips, (
            len(recent), host_skips)
        # No busy loop on ENOBUFS: the work per tick (counted, not timed: every refused frame
        # is one send, never retried) stays that of normal operation.
        assert work_flood <= 1.2 * work_normal + 0.1, (work_normal, work_flood)
        rc, _ = gw.stop()
        assert rc == 0, gw.log()


# Sensor faults, one after the other on the scenario's schedule (t in simulated seconds). The
# sensor has no electrical errors (so the uncalibrated defaults fit it: no flag without a fault)
# and turns at 1800 °/s, so that the online offset estimate (τ = 0.1 s configured here, default
# 0.5 s) always sees ≥ 180° of electrical arc and can flag an offset step within a cycle.
# The first fault starts 43 ms into a Diagnostics cycle (the grids follow the first tick, i.e.
# sim t = 0), so that the next frame comes ~56 ms later: a late flag would miss it.
FAULT_LEN, FAULT_EVERY, FIRST_FAULT = 0.6, 1.6, 2.043
FAULTS = [  # (fault table, flag, inherent detection delay in s, statuses allowed)
    ({"type": "radius-collapse", "scale": 0.3}, "RadiusOutOfRange", 0.001, {"FAULT"}),
    ({"type": "offset", "sin_v": 0.25, "cos_v": -0.2}, "OffsetDrift", 0.06, {"DEGRADED", "FAULT"}),
    ({"type": "hall", "mode": "shifted", "latch": "both", "shift_deg": 180.0}, "HallMismatch", 0.003,
     {"DEGRADED", "FAULT"}),
    ({"type": "stuck-signal"}, "SignalStuck", 0.051, {"FAULT"}),
    ({"type": "diagnostic-band", "band": "low"}, "DiagnosticBand", 0.001, {"FAULT"}),
    ({"type": "saturation", "output": "sin_p", "rail": "high"}, "Saturated", 0.001, {"FAULT"}),
]
# Offset step: the estimate follows a step a little slower than 1 − e^(−t/τ) (32 % after 57 ms
# measured with τ = 0.1 s), and each channel is held against the 50 mV limit: steps of +250 /
# −200 mV cross it in ≈ 40 ms; 60 ms allowed (they keep the outputs inside 17–84 % of Vcc and
# the radius inside 0.87–1.13: no other flag). Stuck: the 50 ms stuck_timeout. Hall: 4 samples
# (2 ms at 2 kHz), both latches 180° off, so that the quadrant disagrees all the time (90° off
# disagrees beyond the 45° tolerance only on half of each quadrant).
# A hold first, so that the sample epoch can be estimated (constant speed alone cannot tell a
# time offset from a zero offset).
FAULT_MOTION = {"start_deg": 0.0, "segments": [
    {"type": "hold", "duration_s": 0.3},
    {"type": "constant", "duration_s": 1e5, "speed_dps": 1800.0}]}
FLAGS = ("RadiusOutOfRange", "OffsetDrift", "HallMismatch", "Saturated", "SensorStale",
         "CalibrationInvalid", "TxOverflow", "DiagnosticBand", "SignalStuck")
# Wall-clock allowance on top of the cycle for the guest (one vCPU shared with the observers),
# plus what the reference sender shows the host did not run the guest (vcan_tests/DESIGN.md).
GUEST_ALLOWANCE_S = 0.1


def test_sensor_faults_raise_their_flag_within_one_cycle(log, reference):
    faults = []
    for k, (table, *_) in enumerate(FAULTS):
        start = FIRST_FAULT + k * FAULT_EVERY
        faults.append(dict(table, start_s=start, end_s=start + FAULT_LEN))
    end_s = FIRST_FAULT + len(FAULTS) * FAULT_EVERY
    scenario = g.scenario_file(log, "faults", FAULT_MOTION, extra={
        "bridge": {"offset_sin_v": 0.0, "offset_cos_v": 0.0, "amplitude_mismatch": 0.0, "beta_deg": 0.0},
        "faults": faults})
    truth = g.MotionTruth(FAULT_MOTION)
    with h.Candump(log, "vcan0", name="candump-faults"), h.FrameCollector("vcan0") as rx, g.Gateway(
            log, "faults", settings={"sim": {"scenario": str(scenario)},
                                     "processing": {"offset_time_constant_s": 0.1}}) as gw:
        gw.wait_first_frame(rx)
        time.sleep(end_s + 0.5)
        rc, _ = gw.stop()
        assert rc == 0, gw.log()
        records = gw.records()
        rx.drain()  # every frame it sent, also when this observer runs late
        stalls = reference.stalls()
        angle_msgs = rx.messages(lambda m: m.arbitration_id == ANGLE)
        diag_msgs = rx.messages(lambda m: m.arbitration_id == DIAG)
    frames = g.decode_angle_frames(angle_msgs)
    g.pair_with_records(frames, records)
    epoch = g.estimate_epoch([f for f in frames if f.record and f.record.sample_mono_ns > 0
                              and (f.record.sample_mono_ns - frames[0].record.sample_mono_ns) < 1.8e9],
                             truth)[0]
    # Sim time of each AngleData frame's sample (its timing record), and of the newest sample a
    # Diagnostics frame covers: its receive stamp in sim time (the grids of the two messages are
    # not aligned; a tick processes every sample due before it sends, so the newest sample is
    # ≤ 0.1 ms older than the send, and the kernel stamp follows the send by ~0.1 ms).
    def sim_t(f):
        return (f.record.sample_mono_ns - epoch) / 1e9 if f.record and f.record.sample_mono_ns else None
    angle_t = [(f.rx_ts, sim_t(f), f) for f in frames]
    rec = records[0]
    epoch_real = (rec.send_real_ns - (rec.send_mono_ns - epoch)) / 1e9  # sim t = 0 in CLOCK_REALTIME
    diags = []
    for m in diag_msgs:
        v = DB.decode(DIAG, m.data)
        diags.append((m.timestamp, m.timestamp - epoch_real - 0.0005, {k for k in FLAGS if v[k]}))
    assert len(diags) >= 0.8 * (end_s + 0.5) / DIAG_S, f"only {len(diags)} Diagnostics frames"
    lines = []
    # No flag before the first fault (after the first 0.6 s: the estimates settle once turning).
    early = [d for d in diags if 0.6 < d[1] < FIRST_FAULT and d[2]]
    assert not early, f"flags before any fault: {early[:5]}"
    for (table, flag, delay, statuses), f in zip(FAULTS, faults):
        ts, te = f["start_s"], f["end_s"]
        # The first Diagnostics frame whose samples reach the fault start + its detection delay
        # must carry the flag; that frame lies within one cycle of the fault start (sim time).
        due = [d for d in diags if d[1] >= ts + delay]
        assert due, f"no Diagnostics frame after the {flag} fault at {ts} s"
        first_due = due[0]
        flagged = [d for d in diags if ts <= d[1] and flag in d[2]]
        first_flag = flagged[0] if flagged else None
        wall = first_flag[0] - (epoch_real + ts) if first_flag else float("nan")
        host = stalls.excuse(epoch_real + ts, first_flag[0]) if first_flag else 0.0
        lines.append(f"{flag}: fault at {ts:.1f} s; first Diagnostics with it covers samples up to "
                     f"+{(first_flag[1] - ts) * 1e3 if first_flag else float('nan'):.0f} ms, received "
                     f"{wall * 1e3:.0f} ms after the fault (guest clock; host accounts for "
                     f"{host * 1e3:.1f} ms); other flags then: "
                     f"{sorted(first_flag[2] - {flag}) if first_flag else '-'}")
        assert flag in first_due[2], (f"{flag}: not in the first Diagnostics frame after the fault "
                                      f"(+{(first_due[1] - ts) * 1e3:.0f} ms sim time): {first_due[2]}")
        # Within one cycle of the fault (sim time = the frames' receive stamps: plus what the
        # host accounts for between the fault and that frame).
        host_due = stalls.excuse(epoch_real + ts, first_due[0])
        assert first_due[1] - ts <= delay + DIAG_S + ANGLE_S + host_due, (first_due, host_due)
        assert wall <= DIAG_S + delay + GUEST_ALLOWANCE_S + host, (
            f"{flag}: {wall * 1e3:.0f} ms after the fault (host accounts for {host * 1e3:.1f} ms)")
        # Status while the fault lasts (from its detection on): DEGRADED or FAULT in every frame.
        inside = [x[2] for x in angle_t if x[1] is not None and ts + delay + 0.002 <= x[1] < te]
        bad = [x.status for x in inside if x.status not in statuses]
        assert inside and not bad, f"{flag}: statuses during the fault {set(x.status for x in inside)}"
        if statuses == {"FAULT"}:
            assert all(x.angle is None for x in inside), f"{flag}: Angle not SNA during the fault"
        # Recovery: no flag in the frames 0.5 s after the fault until the next one.
        calm = [d for d in diags if te + 0.5 <= d[1] < te + FAULT_EVERY - FAULT_LEN - 0.05 and d[2]]
        assert not calm, f"{flag}: flags after the fault ended: {calm[:3]}"
    for line in lines:
        g.report(log, line)


def test_sigterm_exits_0_within_100_ms(log, reference):
    external, own, host = [], [], []
    scenario = str(g.scenario_file(log, "sigterm", TURNING))
    with h.FrameCollector("vcan0") as rx:
        for k in range(5):
            mark = rx.mark()
            gw = g.Gateway(log, f"sigterm-{k}", settings={"sim": {"scenario": scenario}}, timing=False)
            try:
                gw.wait_first_frame(rx, mark)
                time.sleep(0.5)  # handlers installed long ago; steady state
                t_signal = time.time()
                rc, seconds = gw.stop(signal.SIGTERM)
                assert rc == 0, f"exit status {rc} after SIGTERM:\n{gw.log()}"
                external.append(seconds)
                own.append(gw.own_stop_latency_ms())
                host.append(reference.stalls().excuse(t_signal, t_signal + seconds))
            finally:
                gw.close()
    g.report(log, "SIGTERM → exit: measured here (kill → waitpid, guest) "
             + ", ".join(f"{s * 1e3:.1f}" for s in external)
             + " ms; the daemon's own figure: " + ", ".join(f"{x:.1f}" if x is not None else "?" for x in own)
             + " ms; host stall accounted for: " + ", ".join(f"{x * 1e3:.1f}" for x in host)
             + f" ms; host load {h.host_load()}")
    # The daemon's own stop latency (signal to the end of main) for every run, and the one
    # measured from outside (which adds the guest's scheduling of two processes and exit_mmap,
    # 2–120 ms for a plain `sleep` under load, vcan_tests/DESIGN.md): its median, host stalls
    # excepted.
    assert all(x is not None for x in own), "no 'stopped (exit status N), X ms' log line"
    assert all(x < 100.0 + 1e3 * e for x, e in zip(own, host)), (own, host)
    # From outside, net of what the reference sender shows the host did not run the guest.
    assert statistics.median(e - x for e, x in zip(external, host)) < 0.100, (external, host)
