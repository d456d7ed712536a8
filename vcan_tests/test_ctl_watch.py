"""angle-gateway-ctl `status --watch --json` (piped: JSON lines) as an E2E P11 receiver on vcan0:
it keeps up with the real angle-gateway sending AngleData every 1 ms (the same frames, counted
and checked, as an independent python-can receiver in the same guest and the gateway's own
count), and it counts exactly the CRC errors, repeated, skipped and invalid alive counters and
wrong lengths of AngleData frames the test injects while no gateway runs. Judged by the ctl's
JSON readings; no wall-clock bound. Run through scripts/vcan-run (CTest: vcan_e2e_ctl_watch)."""

import json
import signal

import can

import gateway_harness as g
import vcan_harness as h

# AngleData frames the 1 kHz run lasts (the gateway is stopped once the ctl has counted them).
FRAMES_1KHZ = 3000
# A frame no gateway sends, after the gateway stopped: once the independent receiver has it, it
# has every frame the gateway sent before (a CAN_RAW socket keeps the order).
SENTINEL_ID = 0x7FD
# Waits for an observer (the ctl, python-can) to catch up: a busy host may run them seconds late.
CATCH_UP_S = 120.0


def ctl_argv(*args) -> list[str]:
    binary = g.build_tool("gateway/ctl/angle-gateway-ctl", "angle-gateway-ctl")
    return [str(binary), "-i", "vcan0", "--dbc", str(g.DBC_PATH), *args]


class Watch:
    """`angle-gateway-ctl --json status --watch --passive` in the background (sends nothing)."""

    def __init__(self, log_dir, name: str, *args: str):
        self.proc = h.Process(ctl_argv("--json", "status", "--watch", "--passive",
                                       "--interval", "0.2", *args), log_dir, name=name)
        # The first reading: the socket is bound (opened before the first reading is printed).
        h.wait_until(lambda: self.last() or not self.proc.alive(), 60.0,
                     "the ctl's first reading", interval=0.1)
        assert self.proc.alive(), self.proc.errors()

    def last(self) -> dict:
        """The last complete reading ({} before the first). Reads only the file's tail: the
        guest's one vCPU is shared with the ctl under test."""
        with open(self.proc.stdout_path, "rb") as f:
            f.seek(0, 2)
            f.seek(max(0, f.tell() - 16384))
            tail = f.read().decode(errors="replace")
        for line in reversed(tail.split("\n")):
            try:
                return json.loads(line)
            except json.JSONDecodeError:  # the line being written, or a cut one
                continue
        return {}

    def frames(self, message: str) -> int:
        return self.last().get("messages", {}).get(message, {}).get("frames", 0)

    def finish(self) -> dict:
        """SIGINT (Ctrl-C): --watch prints its final reading and exits 0."""
        rc, _ = self.proc.stop(signal.SIGINT, timeout=30.0)
        assert rc == 0, (rc, self.proc.errors())
        return self.last()

    def close(self) -> None:
        self.proc.close()


def wait_for_count(w: Watch, message: str, count: int, what: str) -> None:
    """Until the ctl's reading shows `count` frames of `message` (fails if the ctl exits)."""
    h.wait_until(lambda: w.frames(message) >= count or not w.proc.alive(), CATCH_UP_S, what,
                 interval=0.2)
    assert w.proc.alive(), w.proc.errors()


def test_watch_keeps_up_with_angle_data_at_1_khz():
    h.require_vcan("vcan0")
    log = h.log_dir_for("test_ctl_watch_1khz")
    db = g.dbc()
    ids = {"AngleData": db.id("AngleData"), "Diagnostics": db.id("Diagnostics")}
    filters = [{"can_id": i, "can_mask": 0x7FF, "extended": False}
               for i in (*ids.values(), SENTINEL_ID)]
    with h.FrameCollector("vcan0", can_filters=filters) as rx:
        w = Watch(log, "ctl-watch-1khz", "--cycle", "AngleData=1")
        try:
            with g.Gateway(log, name="gw-1khz", timing=False,
                           settings={"frames": {"angle_data_cycle_ms": 1}}) as gw:
                gw.wait_first_frame(rx)
                wait_for_count(w, "AngleData", FRAMES_1KHZ, f"the ctl to count {FRAMES_1KHZ} frames")
                rc, _ = gw.stop()
                assert rc == 0, gw.log()
            work = gw.work()
            assert work is not None, gw.log()
            h.cansend("vcan0", f"{SENTINEL_ID:03X}#00")
            rx.wait_for(lambda m: m.arbitration_id == SENTINEL_ID, CATCH_UP_S,
                        what="the sentinel after the gateway's last frame")
            seen = {name: rx.messages(lambda m, i=i: m.arbitration_id == i)
                    for name, i in ids.items()}
            # Every frame the gateway sent reached the independent receiver.
            assert len(seen["AngleData"]) == work["angle_frames"] >= FRAMES_1KHZ, work
            assert len(seen["Diagnostics"]) == work["diagnostics_frames"], work
            for name, frames in seen.items():
                wait_for_count(w, name, len(frames), f"the ctl to count the {name} frames")
            final = w.finish()
        finally:
            w.close()
    assert final["kernel_drops"] == 0, final
    checked = g.p11_check_stream(rx.messages(lambda m: m.arbitration_id in ids.values()), db)
    for name, frames in seen.items():
        m = final["messages"][name]
        # The same frames: as many, the first and the last with the same kernel stamps.
        assert m["frames"] == len(frames), (name, m["frames"], len(frames))
        assert abs(m["first_ns"] / 1e9 - frames[0].timestamp) < 2e-6, (name, m, frames[0])
        assert abs(m["last_ns"] / 1e9 - frames[-1].timestamp) < 2e-6, (name, m, frames[-1])
        # Checked as the independent P11 receiver checks them: every frame OK (the ctl's first
        # only synchronises its counter), nothing lost, repeated, out of sequence or corrupt.
        e, ref = m["e2e"], checked[name].counts
        assert ref["OK"] == len(frames), (name, ref, checked[name].errors)
        assert e["frames"] == len(frames) and e["initial"] == 1, (name, e)
        assert e["ok"] == len(frames) - 1, (name, e)
        assert (e["ok_some_lost"], e["lost_frames"], e["repeated"], e["wrong_sequence"],
                e["error"]) == (0, 0, 0, 0, 0), (name, e)
        assert e["last_status"] == "OK", (name, e)
    print(f"1 kHz: {len(seen['AngleData'])} AngleData and {len(seen['Diagnostics'])} Diagnostics "
          f"frames, counted alike by the ctl, python-can and the gateway; the ctl's NONEWDATA "
          f"(1 ms receive cycle, host timing, not judged): "
          f"{final['messages']['AngleData']['e2e']['no_new_data']}")


# The injected AngleData frames: (alive counter, what is wrong with the frame, the P11 status the
# check gives). AngleData's E2EMaxDeltaCounter is 2: one counter skipped is OKSOMELOST, more is
# WRONGSEQUENCE. An ERROR frame leaves the receiver's state as it was.
INJECTED = [
    (0, None, "initial"),  # the ctl's first frame only synchronises its counter
    (1, None, "ok"),
    (1, None, "repeated"),
    (2, None, "ok"),
    (4, None, "ok_some_lost"),  # counter 3 skipped
    (8, None, "wrong_sequence"),  # 5, 6, 7 skipped
    (9, "crc", "wrong_crc"),
    (9, None, "ok"),
    (15, None, "invalid_counter"),  # 15 is never sent (the counter runs 0..14)
    (10, "short", "wrong_length"),  # 7 bytes
    (10, None, "ok"),
    (11, None, "ok"),
    (12, None, "ok"),
    (13, None, "ok"),
    (14, None, "ok"),
    (0, None, "ok"),  # 14 → 0 is one step
]


def injected_frame(counter: int, fault: str | None, angle: float) -> bytes:
    db = g.dbc()
    cfg = g.p11_config("AngleData", db)
    data = bytearray(db.encode("AngleData", Crc=0, AliveCounter=0, Status=0, SecurityDisabled=0,
                               Angle=angle, Turns=0, Velocity=0))
    k = cfg.counter_offset
    data[k // 8] = (data[k // 8] & ~(0x0F << (k % 8))) | (counter << (k % 8))
    data[cfg.crc_offset // 8] = g.p11_crc(cfg, bytes(data)) ^ (0xA5 if fault == "crc" else 0)
    return bytes(data[:7] if fault == "short" else data)


def test_watch_counts_injected_crc_and_counter_errors_exactly():
    # No gateway runs: every AngleData frame on the bus is one the test sent.
    h.require_vcan("vcan0")
    log = h.log_dir_for("test_ctl_watch_injected")
    db = g.dbc()
    angle_id = db.id("AngleData")
    # A receive cycle of 10 min: no time-out (NONEWDATA) falls into the test, so it counts 0.
    w = Watch(log, "ctl-watch-injected", "--cycle", "AngleData=600000")
    try:
        with can.Bus(interface="socketcan", channel="vcan0") as bus:
            for i, (counter, fault, _) in enumerate(INJECTED):
                bus.send(can.Message(arbitration_id=angle_id, is_extended_id=False,
                                     data=injected_frame(counter, fault, 10.0 * i)))
        wait_for_count(w, "AngleData", len(INJECTED), "the ctl to count the injected frames")
        final = w.finish()
    finally:
        w.close()
    # The harness's own P11 receiver agrees with the expectations above (it starts as
    # E2E_P11CheckInit leaves it, so its first frame, counter 0, is OK).
    ref = g.P11Checker(g.p11_config("AngleData", db))
    statuses = [ref.check(injected_frame(c, f, 0.0)) for c, f, _ in INJECTED]
    assert statuses == ["OK", "OK", "REPEATED", "OK", "OKSOMELOST", "WRONGSEQUENCE", "ERROR", "OK",
                        "ERROR", "ERROR", "OK", "OK", "OK", "OK", "OK", "OK"], statuses

    m = final["messages"]["AngleData"]
    e = m["e2e"]
    expected = {k: 0 for k in ("initial", "ok", "ok_some_lost", "repeated", "wrong_sequence",
                               "wrong_crc", "wrong_data_id_nibble", "wrong_length",
                               "invalid_counter", "no_new_data")}
    for _, _, status in INJECTED:
        expected[status] += 1
    assert {k: e[k] for k in expected} == expected, e
    assert e["lost_frames"] == 1, e  # counter 3
    assert e["error"] == 3 and e["frames"] == len(INJECTED) == m["frames"], e
    assert e["last_status"] == "OK" and e["last_counter"] == 0, e
    # The values are the last frame's.
    assert m["signals"]["Angle"] == 10.0 * (len(INJECTED) - 1), m
    assert final["messages"]["Diagnostics"]["frames"] == 0, final
    print(f"injected: {len(INJECTED)} AngleData frames; the ctl's E2E P11 counts: {e}")
