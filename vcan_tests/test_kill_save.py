"""SIGKILL during a SAVE → the next start loads either the old or
the new calibration, never a broken one — 100 trials, each one gateway process.

Each trial: start the gateway on the store the previous trial left, check over CAN what it
loaded (READ_PARAMETER STORE_GENERATION / ZERO_OFFSET_DEG / DIRECTION, Diagnostics
CalibrationInvalid = 0) against the two calibrations the previous trial may have left; then
change zero and direction, SAVE and wait for the ACK (the "old" one, and the save's duration),
change them again, SAVE and SIGKILL the gateway at a random moment (log-uniform from 0.1 ms to
1.5 save round trips after the SAVE frame; the "new" one, or not). Bench mode (security off: the subject is persistence). The store is on
the build dir's file system (hostfs in UML: fsync reaches the host's disk).
Run through scripts/vcan-run (CTest: vcan_e2e_kill_save)."""

import math
import os
import random
import signal
import statistics
import subprocess
import time

import gateway_harness as g
import vcan_harness as h

TRIALS = int(os.environ.get("AGW_KILL_SAVE_TRIALS", "100"))
SEED = int(os.environ.get("AGW_KILL_SAVE_SEED", "20240517"))
HOLD = {"start_deg": 0.0, "segments": [{"type": "hold", "duration_s": 1e5}]}


def fingerprint(client: g.CalClient) -> tuple[int, float, int]:
    """(STORE_GENERATION, ZERO_OFFSET_DEG, DIRECTION) as the gateway reports them (integer,
    float32, integer)."""
    return (int(client.read_parameter("STORE_GENERATION")), client.read_parameter("ZERO_OFFSET_DEG"),
            int(client.read_parameter("DIRECTION")))


def change(client: g.CalClient, rng: random.Random) -> tuple[float, int]:
    """SET_DIRECTION and SET_ZERO to random values; returns (zero, direction) in effect."""
    r = client.command("SET_DIRECTION", Direction=rng.choice(["CCW", "CW"]))
    assert r.result == "ACK", r
    zero = round(rng.uniform(0.0, 359.99), 2)
    for _ in range(100):  # NACK_BUSY until a sample with the new direction was processed
        r = client.command("SET_ZERO", ZeroAngle=zero)
        if r.result != "NACK_BUSY":
            break
        time.sleep(0.01)
    assert r.result == "ACK", r
    _, zero, direction = fingerprint(client)
    return zero, direction


def test_sigkill_during_save_never_leaves_a_broken_calibration():
    h.require_vcan("vcan0")
    log = h.log_dir_for("test_kill_save")
    rng = random.Random(SEED)
    store = log / "calibration.json"
    scenario = g.scenario_file(log, "hold", HOLD)
    settings = {"sim": {"scenario": str(scenario)}}
    diag_id = g.dbc().id("Diagnostics")
    expected = None  # {"old": (gen, zero, dir), "new": (gen, zero, dir)} from the previous trial
    outcomes, save_s, kill_after, starts = [], [], [], []
    save_frame = g.dbc().encode("CalCommand", Command="SAVE")
    # The kill comes from a small real-time helper (tools/kill_after_send.cpp): it writes the SAVE
    # frame and kills DELAY after the write, to the microsecond.
    killer = subprocess.Popen([str(g.build_tool("vcan_tests/agw_vcan_kill_after_send",
                                                "agw_vcan_kill_after_send")),
                               "vcan0", f"{g.dbc().id('CalCommand'):X}", save_frame.hex()],
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                              preexec_fn=h.restore_priority)
    ready = killer.stdout.readline().split()
    assert ready[:1] == ["ready"], ready
    with h.FrameCollector("vcan0") as rx, killer:
        for trial in range(TRIALS + 1):
            mark = rx.mark()
            t0 = time.time()
            gw = g.Gateway(log, f"trial-{trial % 2}", settings=settings, store=store, secure=False,
                           timing=False)
            try:
                gw.wait_first_frame(rx, mark)
                starts.append(time.time() - t0)
                client = g.CalClient(rx, gw.secret)
                loaded = fingerprint(client)
                d = rx.wait_for(lambda m: m.arbitration_id == diag_id, 2.0, since=mark, what="Diagnostics")
                invalid = g.dbc().decode(diag_id, d.data)["CalibrationInvalid"]
                assert invalid == 0, (f"trial {trial}: CalibrationInvalid = 1 after the kill: a broken "
                                      f"calibration was left behind\n{gw.log()}")
                if expected is None:
                    assert loaded[0] == 0, f"a store at the start? {loaded}"
                else:
                    which = [k for k, v in expected.items() if v == loaded]
                    assert which, (f"trial {trial}: loaded {loaded}, neither the old "
                                   f"{expected['old']} nor the new {expected['new']}\n{gw.log()}")
                    outcomes.append(which[0])
                if trial == TRIALS:
                    rc, _ = gw.stop()
                    assert rc == 0, gw.log()
                    break
                # A complete save: the "old" calibration of the next start.
                zero, direction = change(client, rng)
                t = time.monotonic()
                r = client.command("SAVE")  # fsync on a busy host may take seconds
                save_s.append(time.monotonic() - t)
                assert r.result == "ACK", r
                old = (loaded[0] + 1, zero, direction)
                assert fingerprint(client) == old
                # A second one, killed at a random moment.
                zero, direction = change(client, rng)
                # Log-uniform from 0.1 ms to 1.5 save round trips: the commit (rename) may come
                # early in the round trip the test sees, so short delays must be well covered.
                window = 1.5 * statistics.median(save_s)
                delay = math.exp(rng.uniform(math.log(1e-4), math.log(window)))
                killer.stdin.write(f"{gw.pid} {int(delay * 1e6)}\n")
                killer.stdin.flush()
                reply = killer.stdout.readline().split()
                assert len(reply) == 2 and reply[0] != "error", f"kill helper: {reply}"
                kill_after.append((int(reply[1]) - int(reply[0])) / 1e9)
                rc = gw.proc.wait(10)
                assert rc == -signal.SIGKILL, f"trial {trial}: exit {rc} before the kill\n{gw.log()}"
                expected = {"old": old, "new": (old[0] + 1, zero, direction)}
            finally:
                gw.close()
    counts = {k: outcomes.count(k) for k in ("old", "new")}
    by_delay = list(zip(kill_after, outcomes))  # trial k's kill decides trial k+1's outcome
    old_max = max((d for d, o in by_delay if o == "old"), default=float("nan"))
    new_min = min((d for d, o in by_delay if o == "new"), default=float("nan"))
    g.report(log, f"{TRIALS} SIGKILLs during SAVE (seed {SEED}): next start loaded the old calibration "
             f"{counts['old']}×, the new one {counts['new']}×, a broken one 0×; SAVE → ACK "
             f"{statistics.median(save_s) * 1e3:.1f} ms median ({min(save_s) * 1e3:.1f}–"
             f"{max(save_s) * 1e3:.1f}); kill {min(kill_after) * 1e3:.2f}–{max(kill_after) * 1e3:.2f} ms "
             f"after the SAVE frame ({ready[1]}; old ≤ {old_max * 1e3:.2f} ms, new ≥ "
             f"{new_min * 1e3:.2f} ms); start to first AngleData {statistics.median(starts):.2f} s median; "
             f"host load {h.host_load()}")
    killer.stdin.close()
    assert len(outcomes) == TRIALS
    # The kills must have landed on both sides of the save's commit (else the trials did not
    # test a kill *during* a save): at least 5 % each.
    assert min(counts.values()) >= 0.05 * TRIALS, counts
