"""Refusals over CAN. Every command while locked (guarded ones → NACK_LOCKED,
the others answered as documented in gateway/commands/DESIGN.md), a wrong key and the lockout
(three wrong keys → NACK_LOCKED_OUT for 10 s, even with the right key), malformed frames (every
wrong DLC, unknown commands, bad arguments) → the documented NACK, each exactly once and with
nothing changed — and the AngleData stream never stops meanwhile. Every code 0..255 is answered
in its own multiplexer branch (canmatrix decodes each answer).

One gateway (sim source, seed/key on) for the whole module; frames are sent with can-utils'
cansend and with python-can. Run through scripts/vcan-run (CTest: vcan_e2e_refusals)."""

import time

import pytest

import gateway_harness as g
import vcan_harness as h

# Guarded commands (gateway/commands/DESIGN.md): refused with NACK_LOCKED until unlocked.
GUARDED = [
    dict(Command="START_CALIBRATION", Method="ELLIPSE", Revolutions=1, HarmonicOrders=0),
    dict(Command="START_CALIBRATION", Method="HARMONIC_CONSTANT_SPEED", Revolutions=2, HarmonicOrders=0),
    dict(Command="START_CALIBRATION", Method="MULTIPOINT", Revolutions=0, HarmonicOrders=0),
    dict(Command="ADD_POINT", ReferenceAngle=10.0),
    dict(Command="FINISH"),
    dict(Command="SAVE"),
    dict(Command="LOAD"),
    dict(Command="RESET_DEFAULTS"),
    dict(Command="SET_ZERO", ZeroAngle=0.0),
    dict(Command="SET_DIRECTION", Direction="CW"),
]
LOCKOUT_S = 10.0  # kLockoutDuration: three wrong keys lock out for 10 s


@pytest.fixture(scope="module")
def gw():
    h.require_vcan("vcan0")
    log = h.log_dir_for("test_refusals")
    with h.Candump(log, "vcan0") as dump, h.FrameCollector("vcan0") as rx, \
            g.ReferenceSender(log) as reference:
        with g.Gateway(log, settings={"sim": {"scenario": str(g.scenario_file(log, "demo", base="demo"))}}) as gateway:
            first = gateway.wait_first_frame(rx)
            client = g.CalClient(rx, gateway.secret)
            yield dict(log=log, rx=rx, client=client, gw=gateway, first=first, dump=dump,
                       reference=reference)
            rc, _ = gateway.stop()
            assert rc == 0, gateway.log()


def one_response(gw, frame_hex: str | None = None, expect_code: int | None = None,
                 settle: float = 0.3, use_cansend: bool = False, **command) -> g.Response:
    """Send one CalCommand (raw hex with python-can or can-utils' cansend, or a named command
    encoded by canmatrix) and return its response after checking that exactly one CalResponse
    answered it. (cansend is one exec per frame — 20–80 ms of a UML guest's non-preemptible
    kernel time — so it is used for a few frames only.)"""
    c: g.CalClient = gw["client"]
    mark = gw["rx"].mark()
    sent_at = time.time()  # the clock of the frames' kernel stamps
    if frame_hex is not None:
        data = bytes.fromhex(frame_hex)
        r = c.send_data(data, expect_code, with_cansend=use_cansend)
    else:
        args = dict(command)
        r = c.command(args.pop("Command"), **args)
    # `settle` of bus time after the answer, and only answers stamped after the command was
    # sent: a starved observer may still be receiving the previous command's answer.
    gw["rx"].wait_bus_time(r.msg.timestamp + settle, cap=settle + h.OBSERVER_WAIT_S)
    answers = [a for a in c.responses(mark, unasked=False) if a.msg.timestamp >= sent_at]
    assert len(answers) == 1, f"{frame_hex or command}: {len(answers)} responses: {answers}"
    return r


def state(gw) -> g.Response:
    """A READ_PARAMETER (never guarded) to see CalState / SecurityState / generation."""
    return gw["client"].command("READ_PARAMETER", ParameterIndex="STORE_GENERATION")


def test_every_guarded_command_is_refused_while_locked(gw):
    before = state(gw)
    assert (before.cal_state, before.security_state) == ("IDLE", "LOCKED"), before
    for cmd in GUARDED:
        r = one_response(gw, **cmd)
        assert (r.result, r.security_state, r.cal_state) == ("NACK_LOCKED", "LOCKED", "IDLE"), (cmd, r)
    after = state(gw)
    assert (after.cal_state, after["ParameterInteger"]) == ("IDLE", before["ParameterInteger"])


def test_unguarded_commands_while_locked(gw):
    assert one_response(gw, Command="ABORT").result == "ACK"  # returns to nothing: allowed
    r = one_response(gw, Command="READ_PARAMETER", ParameterIndex="CAL_VALID")
    assert (r.result, r["ParameterInteger"]) == ("ACK", 0), r
    # SEND_KEY without a seed: nothing to answer — NACK_WRONG_STATE, not counted as a try.
    r = one_response(gw, Command="SEND_KEY", Key=0x12345678)
    assert (r.result, r.security_state) == ("NACK_WRONG_STATE", "LOCKED"), r
    r = one_response(gw, Command="REQUEST_SEED")
    assert r.result == "ACK" and r["Seed"] != 0 and r.security_state == "LOCKED", r
    r2 = one_response(gw, Command="REQUEST_SEED")
    assert r2["Seed"] != r["Seed"], "the same seed twice"


def test_wrong_keys_lock_out_for_ten_seconds(gw):
    c: g.CalClient = gw["client"]
    for attempt in range(1, 4):
        seed = one_response(gw, Command="REQUEST_SEED")
        assert seed.result == "ACK", (attempt, seed)
        wrong = c.key_for(int(seed["Seed"])) ^ 0x00000001  # the right key with one bit flipped
        r = one_response(gw, Command="SEND_KEY", Key=wrong, settle=0.0)
        expected_state = "LOCKED_OUT" if attempt == 3 else "LOCKED"
        assert (r.result, r.security_state) == ("NACK_WRONG_KEY", expected_state), (attempt, r)
    locked_out_at = r.msg.timestamp
    # Locked out: REQUEST_SEED and SEND_KEY (even the right key for the last seed) are refused.
    r = one_response(gw, Command="SEND_KEY", Key=c.key_for(int(seed["Seed"])), settle=0.0)
    assert (r.result, r.security_state) == ("NACK_LOCKED_OUT", "LOCKED_OUT"), r
    assert one_response(gw, Command="START_CALIBRATION", Method="ELLIPSE", Revolutions=1,
                        HarmonicOrders=0, settle=0.0).result in ("NACK_LOCKED", "NACK_LOCKED_OUT")
    # Probe with REQUEST_SEED until it is granted again: every refusal is NACK_LOCKED_OUT.
    probes = []
    while True:
        r = one_response(gw, Command="REQUEST_SEED", settle=0.0)
        probes.append((round(r.msg.timestamp - locked_out_at, 3), r.result))
        if r.result == "ACK":
            break
        assert r.result == "NACK_LOCKED_OUT", probes
        assert r.msg.timestamp - locked_out_at < LOCKOUT_S + 5, f"still locked out: {probes[-3:]}"
        time.sleep(0.5 if r.msg.timestamp - locked_out_at < LOCKOUT_S - 1 else 0.05)
    lockout = r.msg.timestamp - locked_out_at
    g.report(gw["log"], f"lockout lasted {lockout:.3f} s (probes: {len(probes)})")
    # 10 s measured on the response stamps (same guest clock): granted no earlier than 10 s, and
    # no probe refused later than 10.5 s (command round trip in the guest a few ms, loop
    # jitter) — the gateway's part. When the first probe after the lockout came is the test's
    # (50 ms apart on an idle host; a starved guest runs the test seconds late): reported.
    refused_last = max((t for t, result in probes if result != "ACK"), default=0.0)
    assert lockout >= LOCKOUT_S - 0.05, probes[-3:]
    assert refused_last <= LOCKOUT_S + 0.5, probes[-3:]
    g.report(gw["log"], f"lockout: last refusal at {refused_last:.3f} s, first grant at "
             f"{lockout:.3f} s")
    # After the lockout: the right key unlocks, and a guarded command is accepted.
    r = one_response(gw, Command="SEND_KEY", Key=c.key_for(int(r["Seed"])))
    assert (r.result, r.security_state) == ("ACK", "UNLOCKED"), r
    r = one_response(gw, Command="SET_DIRECTION", Direction="CCW")  # no change: ACK
    assert r.result == "ACK", r


# Malformed frames, sent unlocked (so that a frame that slipped through would act), as hex for
# cansend: (frame, echoed command, documented NACK).
WRONG_LENGTH = [("", 0)] + [(("0A0B000000000000")[: 2 * n], 0x0A) for n in range(1, 8)] + [
    ("01000100", 0x01), ("05", 0x05), ("070000000000", 0x07)]
UNKNOWN = [f"{code:02X}00000000000000" for code in (0, 13, 14, 100, 200, 239, 240, 241, 255)]
BAD_ARGUMENT = [
    ("01030100000000" + "00", 0x01, "START_CALIBRATION Method 3 (no such method)"),
    ("01000000000000" + "00", 0x01, "START_CALIBRATION Revolutions 0"),
    ("01006500000000" + "00", 0x01, "START_CALIBRATION Revolutions 101"),
    ("01010000000000" + "00", 0x01, "HARMONIC_CONSTANT_SPEED Revolutions 0"),
    ("01010100000000" + "00", 0x01, "HARMONIC_CONSTANT_SPEED Revolutions 1 (self-calibration: 2..100)"),
    ("03A08C0000000000", 0x03, "ADD_POINT ReferenceAngle 360.00 (max 359.99)"),
    ("03FFFF0000000000", 0x03, "ADD_POINT ReferenceAngle 655.35"),
    ("08A08C0000000000", 0x08, "SET_ZERO ZeroAngle 360.00"),
    ("0902000000000000", 0x09, "SET_DIRECTION 2"),
    ("09FF000000000000", 0x09, "SET_DIRECTION 255"),
    ("0A0D000000000000", 0x0A, "READ_PARAMETER 13 (no such parameter)"),
    ("0A1F000000000000", 0x0A, "READ_PARAMETER 31"),
    ("0A50000000000000", 0x0A, "READ_PARAMETER 80"),
    ("0AFF000000000000", 0x0A, "READ_PARAMETER 255"),
]


def ensure_unlocked(gw):
    r = state(gw)
    if r.security_state != "UNLOCKED":
        gw["client"].unlock()


def test_wrong_length_frames_get_nack_bad_length(gw):
    ensure_unlocked(gw)
    before = state(gw)
    for k, (frame, code) in enumerate(WRONG_LENGTH):
        r = one_response(gw, frame, code, use_cansend=k % 4 == 0)
        assert (r.command, r.values.get("RejectedCommand"), r.result) == (
            *g.answer_of(code), "NACK_BAD_LENGTH"), (frame, r)
    after = state(gw)
    assert (after.cal_state, after["ParameterInteger"]) == (before.cal_state, before["ParameterInteger"])


def test_unknown_commands_get_nack_unknown_command(gw):
    ensure_unlocked(gw)
    for k, frame in enumerate(UNKNOWN):
        code = int(frame[:2], 16)
        r = one_response(gw, frame, code, use_cansend=k == 0)
        # Also 240/241: the answer is INVALID_COMMAND, never a frame that looks unasked.
        assert (r.named["Command"], r["RejectedCommand"], r.result) == (
            "INVALID_COMMAND", code, "NACK_UNKNOWN_COMMAND"), (frame, r)


def test_bad_arguments_get_nack_bad_argument_and_change_nothing(gw):
    ensure_unlocked(gw)
    before = state(gw)
    for k, (frame, code, what) in enumerate(BAD_ARGUMENT):
        r = one_response(gw, frame, code, use_cansend=k == 0)
        assert (r.command, r.result) == (code, "NACK_BAD_ARGUMENT"), (what, r)
        if code == 0x0A:  # READ_PARAMETER echoes the refused index
            assert r["ParameterIndex"] == int(frame[2:4], 16), (what, r)
    after = state(gw)
    assert (after.cal_state, after.security_state, after["ParameterInteger"]) == (
        "IDLE", "UNLOCKED", before["ParameterInteger"]), after
    assert gw["client"].read_parameter("DIRECTION") == 0  # SET_DIRECTION 2/255 did nothing


def test_frames_that_are_not_commands_get_no_response(gw):
    rx, c = gw["rx"], gw["client"]
    mark = rx.mark()
    for frame in ("6F0#R", "000006F0#0A0B000000000000", "6F1#0A0B000000000000"):
        h.cansend("vcan0", frame)  # remote frame, extended id 0x6F0, another id
    time.sleep(0.5)
    assert c.responses(mark) == [], c.responses(mark)
    assert state(gw).result == "ACK"  # still answering


# The signals of each CalResponse branch (canmatrix decodes the DBC's extended multiplexing).
COMMON = {"Command", "Result", "CalState", "SecurityState"}
BRANCH = {0: {"RejectedCommand"}, 10: {"ParameterIndex", "ParameterValue", "ParameterInteger"},
          11: {"Seed"}}


def test_every_code_is_answered_in_its_own_branch(gw):
    # Every command code 0..255 (8 bytes, arguments 0) and some wrong lengths, decoded with
    # canmatrix: each answer's Command is the code (1..12) or INVALID_COMMAND with the code in
    # RejectedCommand, and no signal of another branch (progress, result, …) is in it. Last in
    # the module: the commands act (SAVE, RESET_DEFAULTS, SET_ZERO, …).
    ensure_unlocked(gw)
    c: g.CalClient = gw["client"]
    mark = gw["rx"].mark()
    frames = [bytes([code]) + bytes(7) for code in range(256)]
    frames += [bytes([code]) * n for code in (0x0A, 0xF0, 0xF1, 0xFF) for n in (1, 3, 7)]
    seen = {}
    for data in frames:
        r = c.send_data(data, None, timeout=10)
        command, rejected = g.answer_of(data[0])
        where = f"{data.hex().upper()}: {r}"
        assert r.command == command, where
        if rejected is not None:
            assert r["RejectedCommand"] == rejected, where
        extra = set(r.values) - COMMON - BRANCH.get(command, set())
        assert not extra, f"{where}: signals of another branch {extra}"
        seen[r.result] = seen.get(r.result, 0) + 1
        time.sleep(0.01)  # paced: the guest's one vCPU is the gateway's too (the stream is judged)
    time.sleep(0.5)
    answers = c.responses(mark)
    assert len(answers) == len(frames), f"{len(answers)} responses to {len(frames)} frames"
    g.report(gw["log"], f"{len(frames)} frames, one answer each, each in its own branch "
             f"(canmatrix): results {seen}")


def test_angle_stream_never_stopped(gw):
    # Over the whole module (≈ 20 s of commands, refusals and a 10 s lockout): AngleData kept its
    # cycle — the same criterion as the cyclic test: no gap over 3 periods the host does not
    # account for (the reference sender beside the gateway was overdue then too: the guest was
    # not scheduled, e.g. during the test's own cansend execs), ≥ 90 % of the frames, and the
    # gateway's own timing (its record: deadline grid, catch-up, wake → send) right throughout.
    # The last test of the module: it stops the gateway to read its timing record.
    db = g.dbc()
    period = db.cycle_s("AngleData")
    msgs = [m for m in gw["rx"].messages(lambda m: m.arbitration_id == db.id("AngleData"))
            if m.timestamp >= gw["first"].timestamp]
    stalls = gw["reference"].stalls()
    rc, _ = gw["gw"].stop()
    assert rc == 0, gw["gw"].log()
    records = gw["gw"].records()
    ts = [m.timestamp for m in msgs]
    span = ts[-1] - ts[0]
    own, excused = g.gaps_not_excused(ts, 3 * period, stalls)
    fmt = lambda gs: [(round(a - ts[0], 2), round(d * 1e3, 1), round(s * 1e3, 1)) for a, d, s in gs] or "none"
    stats = h.period_stats(ts, period)
    frames = g.decode_angle_frames(msgs)
    g.pair_with_records(frames, records)
    audit = g.TimingAudit(records, frames, period, stalls, window=(ts[0] - 0.01, ts[-1]))
    g.report(gw["log"], f"AngleData over {span:.1f} s of refusals: {stats.describe(period)}; gaps "
             f"> 3 periods (s, ms, host stall ms): {fmt(own)}; accounted for by the host: "
             f"{fmt(excused)}; host load {h.host_load()}")
    g.report(gw["log"], f"AngleData timing record: {audit.describe()}")
    assert span > 15
    assert len(ts) >= 0.9 * span / period - audit.excused_skips()
    assert not own, f"AngleData gaps over 3 periods the host does not account for (s after start, ms, host stall ms): {fmt(own)}"
    audit.assert_gateway_timing()
