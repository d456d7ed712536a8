"""angle-gateway-ctl against the real angle-gateway on vcan0: a gateway that is not running (exit
status 3 within the time-out), status (one reading, E2E checks), three wrong keys → the lock-out
in words (before the calibration: an unlocked gateway's seed 0 says "already unlocked"), and a
harmonic calibration with unlock and SAVE in one command, then params. Judged by the ctl's exit
status and output only. Run through scripts/vcan-run (CTest: vcan_e2e_ctl)."""

import json
import signal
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


def test_ctrl_c_during_a_calibration_aborts_it(gw):
    p, out, err = start_calibration(gw, "ctl-sigint")
    p.send_signal(signal.SIGINT)
    rc = p.wait(timeout=60)
    assert rc == 130, (out.read_text(), err.read_text())
    assert "interrupted: sending ABORT" in err.read_text(), err.read_text()
    assert "ABORT: ACK (CalState IDLE)" in err.read_text(), err.read_text()
    r = ctl("--json", "params")
    assert r.returncode == EXIT_OK, r.stderr
    assert json.loads(r.stdout)["CalState"] == "IDLE", r.stdout  # not collecting any more


def test_gateway_killed_during_a_calibration_is_no_answer(gw):
    p, out, err = start_calibration(gw, "ctl-killed")
    gw.kill()
    rc = p.wait(timeout=60)  # the ctl gives up by itself (--timeout 2 s of silence)
    assert rc == EXIT_NO_ANSWER, (out.read_text(), err.read_text())
    assert "went silent" in err.read_text(), err.read_text()
