"""The cyclic frames of the real angle-gateway on vcan0 (period, gaps,
AliveCounter, the AUTOSAR E2E P11 check — all computed here, independently of the project's
code), and a `candump -L` log of the run decoding to the same values with `dbc-tool decode
--json` and with canmatrix.
Timing is attributed (gateway_harness.TimingAudit): the gateway's own part is asserted, the
host's part reported and judged against a reference sender in the same guest; a gateway slowed
on its own path (debug.tick_delay_us) must fail those checks.

One gateway run (sim source, seed/key on): python-can and candump -L receive for 10 s; a few
commands in the middle put CalCommand/CalResponse frames (Intel and Motorola signals, floats)
into the log. Run through scripts/vcan-run (CTest: vcan_e2e_cyclic)."""

import time

from collections import Counter

import pytest

import gateway_harness as g
import vcan_harness as h

RUN_S = 10.0  # the requirement's window: no gap over 3 periods in 10 s


@pytest.fixture(scope="module")
def run():
    h.require_vcan("vcan0")
    log = h.log_dir_for("test_cyclic")
    db = g.dbc()
    with h.Candump(log, "vcan0") as dump, h.FrameCollector("vcan0") as rx, \
            g.ReferenceSender(log) as reference:
        with g.Gateway(log, settings={"sim": {"scenario": str(g.scenario_file(log, "demo", base="demo"))}}) as gw:
            first = gw.wait_first_frame(rx)
            start = rx.mark() - 1
            client = g.CalClient(rx, gw.secret)
            time.sleep(RUN_S / 2)
            responses = [client.command("READ_PARAMETER", ParameterIndex="STORE_GENERATION"),
                         client.command("READ_PARAMETER", ParameterIndex="AMPLITUDE_SIN_MV"),
                         client.command("REQUEST_SEED")]
            # Frame stamps and time.time() are the same guest clock: sleep, do not poll (the
            # observers share the guest's one vCPU with the gateway).
            time.sleep(max(0.0, first.timestamp + RUN_S + 0.5 - time.time()))
            rc, stop_s = gw.stop()
            records = gw.records()
            gw_log = gw.log()
        rx.drain()  # every frame it sent, also when this observer runs late
        time.sleep(0.2)
        stalls = reference.stalls()
        frames = dump.stop_and_parse()
        msgs = rx.messages(None, start)
        everything = rx.messages()  # from before the gateway started: its first frames too
    assert rc == 0, f"angle-gateway exited {rc} after SIGTERM:\n{gw_log}"
    g.report(log, f"host load at start: {h.host_load()}")
    return dict(log=log, db=db, msgs=msgs, first=first, responses=responses, records=records,
                candump=frames, candump_path=dump.stdout_path, gw_log=gw_log, everything=everything,
                stalls=stalls)


def window(run, name):
    """Frames of one message in the 10 s after the first AngleData frame."""
    db = run["db"]
    t0 = run["first"].timestamp
    return [m for m in run["msgs"]
            if m.arbitration_id == db.id(name) and t0 <= m.timestamp <= t0 + RUN_S]


def test_p11_reference_matches_autosar():
    # The harness's own AUTOSAR E2E P11 must be right before it judges the gateway's frames.
    # Crc_CalculateCRC8: the CRC catalogue's check value and the CRC library's vectors.
    assert g.crc_calculate_crc8(b"123456789") == 0x4B
    assert g.crc_calculate_crc8(bytes([0x00, 0x00, 0x00, 0x00])) == 0x59
    assert g.crc_calculate_crc8(bytes([0xF2, 0x01, 0x83])) == 0x37
    # IsFirstCall = FALSE continues a previous result: pieces give the CRC of the whole.
    assert g.crc_calculate_crc8(b"6789", g.crc_calculate_crc8(b"12345"), False) == 0x4B
    # The PRS's Profile 11 examples: data ID 0x123, zero data, counters 0 and 1 → 0xCC, 0x91
    # (BOTH); NIBBLE (nibble 1 in the high nibble of byte 1) → 0x2A, 0x77.
    prs = g.P11Config(data_id=0x123)
    assert g.p11_crc(prs, bytes(8)) == 0xCC and g.p11_crc(prs, bytes([0, 1]) + bytes(6)) == 0x91
    prs_nibble = g.P11Config(data_id=0x123, data_id_mode="NIBBLE")
    assert g.p11_crc(prs_nibble, bytes([0, 0x10]) + bytes(6)) == 0x2A
    assert g.p11_crc(prs_nibble, bytes([0, 0x11]) + bytes(6)) == 0x77
    # The known answer: 190#..1B917900C05600 with data id 0x0A10 carries CRC 0xFA (0x86 would
    # be the plain SAE J1850 CRC with initial value 0xFF, which a P11 receiver rejects).
    cfg = g.P11Config(data_id=0x0A10, max_delta_counter=2)
    assert g.p11_crc(cfg, bytes.fromhex("861B917900C05600")) == 0xFA
    assert g.crc_calculate_crc8(bytes.fromhex("100A1B917900C05600")) == 0x86
    # The check states from a crafted sequence (the first frame after CheckInit's counter 14).
    def frame(counter):
        f = bytearray(bytes.fromhex("001B917900C05600"))
        f[1] = (f[1] & 0xF0) | counter
        f[0] = g.p11_crc(cfg, f)
        return bytes(f)
    rx = g.P11Checker(cfg)
    got = [rx.check(x) for x in (frame(0), frame(1), frame(1), frame(3), frame(7), None,
                                 bytes.fromhex("861B917900C05600"), frame(8)[:7], frame(8))]
    assert got == ["OK", "OK", "REPEATED", "OKSOMELOST", "WRONGSEQUENCE", "NONEWDATA", "ERROR",
                   "ERROR", "OK"], got
    # The DBC declares what a receiver needs.
    assert g.p11_config("AngleData") == cfg
    assert g.p11_config("Diagnostics") == g.P11Config(data_id=0x0A11, max_delta_counter=2)
    assert g.p11_config("CalResponse") is None


def angle_audit(run) -> g.TimingAudit:
    """The AngleData frames of the 10 s window, attributed (records, receive stamps, reference)."""
    db = run["db"]
    frames = g.decode_angle_frames(window(run, "AngleData"))
    g.pair_with_records(frames, run["records"])
    t0 = run["first"].timestamp
    return g.TimingAudit(run["records"], frames, db.cycle_s("AngleData"), run["stalls"],
                         window=(t0 - 0.01, t0 + RUN_S))


@pytest.mark.parametrize("name", ["AngleData", "Diagnostics"])
def test_cycle_time_and_gaps(run, name):
    db = run["db"]
    period = db.cycle_s(name)  # GenMsgCycleTime from the DBC (10 / 100 ms)
    ts = [m.timestamp for m in window(run, name)]
    stats = h.period_stats(ts, period)
    t0 = run["first"].timestamp
    # Gaps over 3 periods are the gateway's unless the reference sender beside it (same guest,
    # same run, higher priority) was overdue for the excess too: then the host did not run the
    # guest (vcan_tests/DESIGN.md, "Timing: what a test may bound").
    own, excused = g.gaps_not_excused(ts, 3 * period, run["stalls"])
    fmt = lambda gs: ", ".join(f"{d * 1e3:.1f} ms at +{a - t0:.2f} s (host stall {s * 1e3:.1f} ms)"
                               for a, d, s in gs) or "none"
    g.report(run["log"], f"{name}: {stats.describe(period)}; gaps > 3 periods: {fmt(own)}; "
             f"accounted for by the host: {fmt(excused)}; {run['stalls'].describe()}; host load "
             f"{h.host_load()}")
    if name == "AngleData":
        # The gateway's own view, frame by frame: its deadline grid, catch-up, wake → send.
        audit = angle_audit(run)
        g.report(run["log"], f"{name} timing record: {audit.describe()}")
        audit.assert_gateway_timing()
        host_skips = audit.excused_skips()
    else:
        host_skips = g.periods_skipped(excused, period)
    # Frames expected in 10 s: the window must be filled, not just regular where it has frames
    # (deadlines the host made the gateway skip — a stall longer than a period — excepted).
    assert stats.count >= 0.9 * RUN_S / period - 1 - host_skips, f"{name}: only {stats.count + 1} frames in {RUN_S} s"
    # Mean period within ±10 % of the DBC cycle time (beyond what those skips add) ...
    assert abs(stats.mean - period) <= 0.10 * period + period * host_skips / stats.count, \
        f"{name}: {stats.describe(period)} ({host_skips} deadlines skipped for host stalls)"
    # ... and no gap over 3 periods in 10 s that the host does not account for.
    assert not own, (f"{name}: {len(own)} gaps over 3 periods ({3 * period * 1e3:g} ms) the host does "
                     f"not account for: {fmt(own)}")


def test_timing_checks_catch_a_gateway_slowed_on_its_own_path():
    # The test of the test: the same checks on a gateway that sleeps in its own tick
    # (debug.tick_delay_us, test-only) must fail, every time. 3 ms per tick: the wake → send
    # median; 50 ms per tick: gaps, skipped deadlines and late wake-ups the host does not
    # account for (the reference sender stays on time).
    log = h.log_dir_for("test_cyclic_slowed")
    db = g.dbc()
    period = db.cycle_s("AngleData")
    for delay_us, expect in ((3000, "wake → send median"), (50000, "no tick ran")):
        with h.FrameCollector("vcan0") as rx, g.ReferenceSender(log, f"reference-{delay_us}") as ref:
            with g.Gateway(log, f"slowed-{delay_us}", settings={
                    "sim": {"scenario": str(g.scenario_file(log, "demo", base="demo"))},
                    "debug": {"tick_delay_us": delay_us}}) as gw:
                first = gw.wait_first_frame(rx)
                time.sleep(max(0.0, first.timestamp + 2.0 - time.time()))
                rc, _ = gw.stop()
                assert rc == 0, gw.log()
                records = gw.records()
            rx.drain()
            stalls = ref.stalls()
            msgs = [m for m in rx.messages(lambda m: m.arbitration_id == db.id("AngleData"))
                    if first.timestamp <= m.timestamp <= first.timestamp + 2.0]
        frames = g.decode_angle_frames(msgs)
        g.pair_with_records(frames, records)
        audit = g.TimingAudit(records, frames, period, stalls,
                              window=(first.timestamp - 0.01, first.timestamp + 2.0))
        g.report(log, f"tick_delay_us = {delay_us}: {audit.describe()}")
        problems = audit.gateway_problems()
        assert any(expect in p for p in problems), (delay_us, problems[:5])
        with pytest.raises(AssertionError):
            audit.assert_gateway_timing()
        if delay_us >= 50000:
            own, _ = g.gaps_not_excused([m.timestamp for m in msgs], 3 * period, stalls)
            assert own, "a gateway that sleeps 50 ms per tick made no gap the host does not excuse"


@pytest.mark.parametrize("name", ["AngleData", "Diagnostics"])
def test_alive_counter_increments_and_wraps_after_14(run, name):
    db = run["db"]
    msgs = [m for m in run["msgs"] if m.arbitration_id == db.id(name)]
    counters = [db.decode(m.arbitration_id, m.data)["AliveCounter"] for m in msgs]
    assert len(counters) > 30
    assert set(counters) == set(range(15)), f"{name}: counter values {sorted(set(counters))}"
    bad = [(i, a, b) for i, (a, b) in enumerate(zip(counters, counters[1:])) if b != (a + 1) % 15]
    assert not bad, f"{name}: AliveCounter jumps (index, from, to): {bad[:10]}"


@pytest.mark.parametrize("name", ["AngleData", "Diagnostics"])
def test_every_frame_passes_the_autosar_e2e_p11_check(run, name):
    # A receiver configured from the DBC (harness's own P11, not the project's C++), listening
    # from before the gateway started: every frame of the uninterrupted run is OK, the first one
    # too (counter 0 after E2E_P11CheckInit's 14).
    db = run["db"]
    msgs = [m for m in run["everything"] if m.arbitration_id == db.id(name)]
    assert len(msgs) > 30 and all(len(m.data) == 8 for m in msgs)
    rx = g.P11Checker(g.p11_config(name))
    states = [rx.check(bytes(m.data)) for m in msgs]
    g.report(run["log"], f"{name}: E2E P11 over {len(msgs)} frames: {rx.counts}")
    bad = [(i, s, bytes(m.data).hex()) for i, (s, m) in enumerate(zip(states, msgs)) if s != "OK"]
    assert not bad, f"{name}: {len(bad)} of {len(msgs)} frames not OK, e.g. {bad[:3]}; errors {rx.errors}"
    # The check can fail: the same frames under the other message's data id are all ERROR, and
    # none carries the plain SAE J1850 CRC (initial value 0xFF) of the old scheme.
    other = g.P11Checker(g.p11_config("Diagnostics" if name == "AngleData" else "AngleData"))
    assert {other.check(bytes(m.data)) for m in msgs} == {"ERROR"}
    data_id = db.data_id(name)
    assert all(m.data[0] != g.crc_calculate_crc8(bytes([data_id & 0xFF, data_id >> 8]) + bytes(m.data[1:]))
               for m in msgs)


def test_commands_were_answered(run):
    # Sanity of the command traffic that the candump log test decodes (one response each, as
    # asked).
    r = run["responses"]
    assert [x.result for x in r] == ["ACK"] * 3, r
    assert r[0].named["ParameterIndex"] == "STORE_GENERATION" and r[0]["ParameterInteger"] == 0
    assert r[1]["ParameterValue"] > 0  # default amplitude (mV)
    assert r[2]["Seed"] != 0 and r[2].security_state == "LOCKED"


def test_candump_log_decodes_the_same_with_dbc_tool_and_canmatrix(run):
    summary = g.compare_candump_decoders(run["candump_path"])
    g.report(run["log"], f"candump -L log: {summary}")
    # The log is the bus: every frame the independent python-can client received after the first
    # AngleData frame is in the candump log, byte for byte (candump ran before and after it).
    logged = Counter((f.can_id, f.data) for f in run["candump"])
    seen = Counter((m.arbitration_id, bytes(m.data)) for m in run["msgs"])
    missing = seen - logged
    assert not missing, f"{sum(missing.values())} frames python-can received are not in the log"
    assert summary["frames"] >= sum(seen.values())
    # ≥ 9 s of the 10 ms schedule in the log: frames sent, plus the deadlines the gateway skipped
    # (by design, never sent late in a burst) while a busy host did not run the guest — those
    # skips are judged by the timing tests, not here.
    skipped = sum(r.skipped for r in run["records"])
    assert summary["by_name"].get("AngleData", 0) + skipped >= 900, skipped
    assert summary["by_name"].get("Diagnostics", 0) >= 90
    assert summary["by_name"].get("CalCommand", 0) == 3 and summary["by_name"].get("CalResponse", 0) == 3


# The work per tick (gateway/DESIGN.md, "Work per tick"): the deployed configuration (sample tick
# 1 ms, AngleData 10 ms and Diagnostics 100 ms from the DBC, no timing record) makes exactly
# epoll_wait + read (the timerfd) per tick — no clock read: the timer's deadline is the tick's
# time —, one send per AngleData frame (with Diagnostics in the same sendmmsg); the timing
# record adds no call per frame once its cycle clock is calibrated (≈ 1 s after the start: both
# runs below last longer, so their difference is the steady state), only four clock reads a
# second. Anything else in steady state must stay below one call per 100 ticks.
TARGET_PER_TICK = {"epoll_wait": 1, "read": 1}
CLOCK_READS_PER_RECORDED_FRAME = 0
OTHER_PER_TICK_MAX = 0.01


def work_check(log, label, timing):
    settings = {"sim": {"scenario": str(g.scenario_file(log, f"work-{label}", base="demo"))}}
    short_c, short_w, _ = g.gateway_syscalls(log, f"work-{label}-short", settings, 1.5, timing=timing)
    long_c, long_w, text = g.gateway_syscalls(log, f"work-{label}-long", settings, 5.0, timing=timing)
    calls = g.steady_difference(short_c, long_c)
    ticks = long_w["ticks"] - short_w["ticks"]
    frames = long_w["angle_frames"] - short_w["angle_frames"]
    per_tick = {k: v / ticks for k, v in calls.items()}
    sends = calls.pop("send", 0) + calls.pop("sendmmsg", 0)
    clocks = calls.pop("clock_gettime", 0)
    clocks_expected = CLOCK_READS_PER_RECORDED_FRAME * frames if timing else 0
    base = {k: calls.pop(k, 0) for k in TARGET_PER_TICK}
    other = sum(calls.values())
    total = sum(base.values()) + sends + clocks + other
    own = long_w["syscalls"] - short_w["syscalls"]
    g.report(log, f"work per tick ({label}): {ticks} ticks, {frames} AngleData frames; "
             f"{total / ticks:.3f} calls per tick, {total / max(1, frames):.2f} per AngleData frame: "
             + ", ".join(f"{k} {v:.3f}" for k, v in sorted(per_tick.items(), key=lambda x: -x[1]))
             + f"; the gateway's own count {own / ticks:.3f} per tick; host load {h.host_load()}")
    return dict(ticks=ticks, frames=frames, base=base, sends=sends, other=other, calls=calls,
                clocks=clocks, clocks_expected=clocks_expected, total=total, own=own)


@pytest.mark.parametrize("timing", [False, True], ids=["deployed", "timing-record"])
def test_work_per_tick_stays_at_its_target(timing):
    h.require_vcan("vcan0")
    log = h.log_dir_for(f"test_cyclic_work_{'timing' if timing else 'deployed'}")
    w = work_check(log, "timing" if timing else "deployed", timing)
    assert w["ticks"] > 2000 and w["frames"] > 200, w
    assert w["base"]["epoll_wait"] <= w["ticks"] * (1 + OTHER_PER_TICK_MAX), w
    assert w["base"]["read"] <= w["ticks"] * (1 + OTHER_PER_TICK_MAX), w
    assert w["clocks"] <= w["clocks_expected"] + OTHER_PER_TICK_MAX * w["ticks"], w
    assert w["sends"] <= w["frames"], w
    assert w["other"] <= OTHER_PER_TICK_MAX * w["ticks"], f"other calls in steady state: {w['calls']}"
    # The gateway's own counters (its work line, the status line) see every one of them.
    assert abs(w["own"] - w["total"]) <= 0.01 * w["total"], w


def test_work_counter_misses_no_system_call():
    # strace -c -f attached to the running gateway sees every system call (at a cost that slows
    # it: the pattern per tick changes, the set of calls does not): in steady state nothing that
    # the work counters do not count.
    h.require_vcan("vcan0")
    log = h.log_dir_for("test_cyclic_work_strace")
    settings = {"sim": {"scenario": str(g.scenario_file(log, "work-strace", base="demo"))}}
    calls, work, _ = g.gateway_syscalls(log, "strace", settings, 3.0, strace=True, timing=True)
    counted = set(TARGET_PER_TICK) | {"clock_gettime", "send", "sendto", "sendmmsg", "recvmsg",
                                      "write"}
    g.report(log, f"strace -c -f -p, steady state ({work['ticks']} ticks in the whole run): {calls}")
    # strace names send() "sendto"; attaching and detaching interrupt a blocked call or two
    # (restart_syscall; the idle worker thread's futex wait).
    stray = {k: v for k, v in calls.items()
             if k not in counted and not (k in ("restart_syscall", "futex") and v <= 2)}
    assert calls.get("epoll_wait", 0) > 100, calls
    assert not stray, f"system calls in steady state that the work counters do not count: {stray}"
