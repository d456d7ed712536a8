"""Smoke test of the whole vcan chain, run through scripts/vcan-run:
cansend → kernel vcan0 → candump -L and python-can (kernel timestamps), and python-can → candump.
It fails (never skips) when there is no vcan."""

import time

import can
import pytest

import vcan_harness as h


def test_runs_under_vcan_run():
    # The runner's contract: the command is told how it is running.
    assert h.vcan_mode() in ("host", "uml"), "AGW_VCAN_MODE unset: run through scripts/vcan-run"


def test_missing_interface_is_a_failure_not_a_skip():
    with pytest.raises(h.VcanUnavailable, match="vcan9"):
        h.require_vcan("vcan9")


def test_cansend_reaches_candump_and_python_can(vcan, logdir):
    with h.Candump(logdir, vcan) as dump, h.FrameCollector(vcan) as rx:
        t_before = time.time()
        h.cansend(vcan, "123#DEADBEEF")
        h.cansend(vcan, "1ABCDE01#0102")
        std = rx.wait_for(lambda m: m.arbitration_id == 0x123, timeout=2.0, what="id 0x123")
        ext = rx.wait_for(lambda m: m.arbitration_id == 0x1ABCDE01, timeout=2.0,
                          what="id 0x1ABCDE01")
        t_after = time.time()
        h.wait_until(lambda: len(dump.output().splitlines()) >= 2, 2.0, "candump to log 2 frames")
        frames = dump.stop_and_parse()

    assert bytes(std.data) == bytes.fromhex("DEADBEEF") and not std.is_extended_id
    assert bytes(ext.data) == b"\x01\x02" and ext.is_extended_id
    # Kernel receive timestamps (SO_TIMESTAMPNS, CLOCK_REALTIME) lie between our two clock reads;
    # 1 ms of slack covers only rounding, so a zero, monotonic or user-space stamp fails.
    assert t_before - 1e-3 <= std.timestamp <= ext.timestamp <= t_after + 1e-3

    lines = [f.candump().split(" ", 1)[1] for f in frames]
    assert lines == ["vcan0 123#DEADBEEF", "vcan0 1ABCDE01#0102"]
    # candump (SO_TIMESTAMP, µs) and python-can (ns) read the same per-frame kernel stamp.
    assert abs(frames[0].timestamp - std.timestamp) < 2e-6
    assert abs(frames[1].timestamp - ext.timestamp) < 2e-6


def test_python_can_send_reaches_candump(vcan, logdir):
    with h.Candump(logdir, vcan) as dump, can.Bus(interface="socketcan", channel=vcan) as bus:
        bus.send(can.Message(arbitration_id=0x321, data=b"\x11\x22\x33", is_extended_id=False))
        h.wait_until(lambda: dump.output().strip() != "", 2.0, "candump to log the frame")
        frames = dump.stop_and_parse()
    assert [(f.can_id, f.data) for f in frames] == [(0x321, b"\x11\x22\x33")]
