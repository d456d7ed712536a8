"""angle-gateway-ctl against the real angle-gateway on vcan0: a gateway that is not running (exit
status 3 within the time-out), status (one reading, E2E checks), three wrong keys → the lock-out
in words (before the calibration: an unlocked gateway's seed 0 says "already unlocked"), a
harmonic calibration with unlock and SAVE in one command, then params; the time a calibration
session adds beyond the gateway's collection and fit (`--timing`: the ctl's own part bounded,
the rest reported); SIGINT/SIGTERM and the collection time-out during a calibration abort it
(the gateway is IDLE afterwards); a gateway killed during one. Judged by the ctl's exit status
and output only. Run through scripts/vcan-run (CTest: vcan_e2e_ctl); `status --watch` is in
test_ctl_watch.py."""

import json
import os
import signal
import statistics
import subprocess
import time

import pytest

import gateway_harness as g
import vcan_harness as h

EXIT_OK, EXIT_REFUSED, EXIT_NO_ANSWER = 0, 1, 3


def ctl_argv(*args) -> list[str]:
    binary = g.build_tool("gateway/ctl/angle-gateway-ctl", "angle-gateway-ctl")
    return [str(binary), "-i", "vcan0", "--dbc", str(g.DBC_PATH), *args]


def start_calibration(gw, log_name: str):
    """A long harmonic calibration in the background, once its progress shows (stdout file)."""
    out = gw.log_dir / f"{log_name}.out"
    err = gw.log_dir / f"{log_name}.err"
    with open(out, "w") as o, open(err, "w") as e:
        p = subprocess.Popen(ctl_argv("-k", str(gw.key_path), "calibrate", "--method",
                                      "harmonic", "--revolutions", "50", "--no-save"),
                             stdout=o, stderr=e, stdin=subprocess.DEVNULL)
    h.wait_until(lambda: "progress" in out.read_text() or p.poll() is not None, 30.0,
                 "the ctl to show progress")
    assert p.poll() is None, (out.read_text(), err.read_text())
    return p, out, err


def ctl(*args, timeout: float = 120.0) -> subprocess.CompletedProcess:
    return subprocess.run(ctl_argv(*args), capture_output=True, text=True, timeout=timeout,
                          stdin=subprocess.DEVNULL)


# First, before the module's gateway starts.
def test_gateway_not_running_is_no_answer_within_the_timeout():
    h.require_vcan("vcan0")
    r = ctl("--timeout", "1", "save", timeout=60.0)  # a hang fails as TimeoutExpired
    assert r.returncode == EXIT_NO_ANSWER, r.stderr
    assert "no answer to SAVE within 1000 ms" in r.stderr, r.stderr
    assert "is angle-gateway running there?" in r.stderr, r.stderr


@pytest.fixture(scope="module")
def gw():
    h.require_vcan("vcan0")
    log = h.log_dir_for("test_ctl")
    path = g.scenario_file(log, "ctl", g.CAL_MOTION)
    with h.FrameCollector("vcan0") as rx:
        with g.Gateway(log, name="ctl", settings={"sim": {"scenario": str(path)}}) as gateway:
            gateway.wait_first_frame(rx)
            yield gateway
            if gateway.alive():  # the last test kills it on purpose
                rc, _ = gateway.stop()
                assert rc == 0, gateway.log()


def test_status_one_reading(gw):
    r = ctl("--json", "status")
    assert r.returncode == EXIT_OK, r.stderr
    s = json.loads(r.stdout)
    angle = s["messages"]["AngleData"]
    assert angle["frames"] >= 1 and 0.0 <= angle["signals"]["Angle"] < 360.0, s
    assert angle["e2e"]["error"] == 0, s
    assert s["messages"]["Diagnostics"]["e2e"]["error"] == 0, s
    assert s["gateway"]["SecurityState"] == "LOCKED", s


def test_three_wrong_keys_show_the_lockout(gw, tmp_path):
    # Before the calibration: the gateway is still LOCKED (an unlock lasts 60 s).
    wrong = tmp_path / "wrong.key"
    g.write_key_file(wrong, "ff" * 32)
    outcomes = [ctl("-k", str(wrong), "unlock") for _ in range(3)]
    assert [o.returncode for o in outcomes] == [EXIT_REFUSED] * 3, [o.stderr for o in outcomes]
    assert all("NACK_WRONG_KEY" in o.stderr for o in outcomes), [o.stderr for o in outcomes]
    assert "LOCKED_OUT" in outcomes[2].stderr, outcomes[2].stderr
    locked = ctl("-k", str(gw.key_path), "unlock")
    assert locked.returncode == EXIT_REFUSED, locked.stderr
    assert "NACK_LOCKED_OUT" in locked.stderr and "s left" in locked.stderr, locked.stderr
    time.sleep(10.5)  # the gateway's 10 s lock-out
    assert ctl("-k", str(gw.key_path), "unlock").returncode == EXIT_OK


def test_calibrate_unlock_and_save_in_one_command(gw):
    r = ctl("-k", str(gw.key_path), "calibrate", "--method", "harmonic", "--save")
    assert r.returncode == EXIT_OK, (r.stdout, r.stderr, gw.log())
    assert "unlocked" in r.stdout, r.stdout
    assert "progress 100 %" in r.stdout, r.stdout
    assert "fit: ACK" in r.stdout and "RMS_ANGLE_RESIDUAL_DEG" in r.stdout, r.stdout
    assert "SAVE: ACK (CalState SAVED)" in r.stdout, r.stdout
    p = ctl("--json", "params")
    assert p.returncode == EXIT_OK, p.stderr
    params = json.loads(p.stdout)
    assert params["parameters"]["CAL_VALID"] == 1, params
    assert params["CalState"] == "SAVED", params


# The ctl's own work between an answer and its next request (decode the answer, print the
# result, encode, send: a few system calls, tens of µs on a host; 0.2-22 ms in a UML guest at
# load 16, where first-touch page faults and the SCHED_FIFO gateway's ticks come in): each such
# step may take this much — the target's whole budget for what a session adds — beyond what the
# host accounts for (the reference sender's stalls, vcan_tests/DESIGN.md "Timing"). The
# start-up (DBC, socket, libcrypto) is reported, not bounded: exec and page faults in the guest
# are the host's.
CTL_GAP_MAX_S = 0.050
# Sessions timed (AGW_CTL_TIMING_SESSIONS=20 for the figure in gateway/ctl/DESIGN.md).
TIMING_SESSIONS = int(os.environ.get("AGW_CTL_TIMING_SESSIONS", "3"))


def test_calibration_session_adds_little_beyond_the_collection_and_fit(gw):
    sessions = []
    with g.ReferenceSender(gw.log_dir, name="ctl-reference") as ref:
        for _ in range(TIMING_SESSIONS):
            t0 = time.monotonic()
            r = ctl("-k", str(gw.key_path), "--json", "--timing", "calibrate", "--method",
                    "ellipse", "--save")
            wall = time.monotonic() - t0
            assert r.returncode == EXIT_OK, (r.stdout, r.stderr, gw.log())
            timing = [json.loads(line) for line in r.stdout.splitlines()
                      if line.startswith('{"event":"timing"')]
            assert len(timing) == 1, r.stdout
            assert "timing: collection and fit" in r.stderr, r.stderr
            sessions.append((timing[0], wall))
        stalls = ref.stalls()
    for t, wall in sessions:
        print(f"session {t['session_ms']:.1f} ms (process {wall * 1e3:.1f} ms): " + ", ".join(
            f"{p['what']} {p['ms']:.2f}" for p in t["pieces"]))
    late = []
    for t, _ in sessions:
        pieces = t["pieces"]
        waits = [p["what"] for p in pieces if not p["ctl"]]
        # Unlocked by the earlier tests or not (seed 0: no SEND_KEY), the session is one command.
        assert waits[0] == "REQUEST_SEED round trip", pieces
        assert waits[-3:] == ["START_CALIBRATION round trip", "collection and fit",
                              "SAVE round trip"], pieces
        assert abs(sum(p["ms"] for p in pieces) - t["session_ms"]) < 0.01, t
        assert abs(t["added_ms"] - t["round_trips_ms"] - t["ctl_ms"]) < 0.01, t
        for p in pieces:  # from an answer to the next request: the ctl's own doing
            if p["ctl"] and p["what"] not in ("start-up",) and not p["what"].endswith("→ end"):
                excuse = stalls.excuse(p["from_s"], p["to_s"])
                if p["ms"] / 1e3 > CTL_GAP_MAX_S + excuse:
                    late.append((p["what"], round(p["ms"], 2), round(excuse * 1e3, 2)))
    # One step may be late unseen by the reference (the host holding the ctl's host process back
    # while the guest runs another, vcan_tests/DESIGN.md); a slow ctl is late in every session.
    assert len(late) <= 1, (late, stalls.describe())
    med = {k: statistics.median(t[k] for t, _ in sessions)
           for k in ("session_ms", "collection_and_fit_ms", "added_ms", "round_trips_ms",
                     "ctl_ms")}
    startup = statistics.median(p["ms"] for t, _ in sessions for p in t["pieces"]
                                if p["what"] == "start-up")
    wall = statistics.median(w for _, w in sessions) * 1e3
    print(f"{len(sessions)} ellipse sessions (unlock, calibrate, save), medians: added "
          f"{med['added_ms']:.1f} ms beyond the collection and fit ({med['collection_and_fit_ms']:.1f}"
          f" ms): round trips {med['round_trips_ms']:.1f} ms, the ctl's own {med['ctl_ms']:.1f} ms "
          f"(start-up in main() {startup:.1f} ms); process wall time {wall:.1f} ms, so "
          f"{wall - med['session_ms']:.1f} ms before main() and after (exec, loading, "
          f"subprocess); {stalls.describe()}; steps over {CTL_GAP_MAX_S * 1e3:.0f} ms beyond "
          f"the excuse (step, ms, excuse ms): {late}")


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_signal_during_a_calibration_aborts_it(gw, sig):
    p, out, err = start_calibration(gw, f"ctl-{sig.name.lower()}")
    p.send_signal(sig)
    rc = p.wait(timeout=60)
    assert rc == 130, (out.read_text(), err.read_text())
    assert "interrupted: sending ABORT" in err.read_text(), err.read_text()
    assert "ABORT: ACK (CalState IDLE)" in err.read_text(), err.read_text()
    r = ctl("--json", "params")
    assert r.returncode == EXIT_OK, r.stderr
    assert json.loads(r.stdout)["CalState"] == "IDLE", r.stdout  # not collecting any more


def test_collection_time_out_aborts_the_calibration(gw):
    # 50 revolutions at 360 deg/s take 50 s; the ctl gives up after 1 s and aborts.
    r = ctl("-k", str(gw.key_path), "calibrate", "--method", "harmonic", "--revolutions", "50",
            "--collect-timeout", "1", "--no-save")
    assert r.returncode == EXIT_NO_ANSWER, (r.stdout, r.stderr)
    assert "the collection did not end within 1 s" in r.stderr, r.stderr
    assert "time-out: sending ABORT" in r.stderr, r.stderr
    assert "ABORT: ACK (CalState IDLE)" in r.stderr, r.stderr
    p = ctl("--json", "params")
    assert p.returncode == EXIT_OK, p.stderr
    assert json.loads(p.stdout)["CalState"] == "IDLE", p.stdout  # not collecting any more


def test_gateway_killed_during_a_calibration_is_no_answer(gw):
    p, out, err = start_calibration(gw, "ctl-killed")
    gw.kill()
    rc = p.wait(timeout=60)  # the ctl gives up by itself (--timeout 2 s of silence)
    assert rc == EXIT_NO_ANSWER, (out.read_text(), err.read_text())
    assert "went silent" in err.read_text(), err.read_text()
