"""Tests of scripts/vcan-run itself, run on the host (each case boots a guest where the host has
no vcan): exit status, stdout/stderr byte for byte, cwd/environment, writes to the build dir,
nesting, --timeout, SIGTERM cleanup, usage errors."""

import os
import signal
import socket
import subprocess
import time
from pathlib import Path

import pytest

import vcan_harness as h

RUNNER = str(h.REPO / "scripts" / "vcan-run")
# Generous bounds for a boot on a loaded 2-core machine (idle: ~1-2 s a run, see DESIGN.md).
BOOT_SLACK = 60


def vcan_run(*args, cwd=None, env=None, timeout=BOOT_SLACK + 60, input_bytes=None):
    full_env = dict(os.environ)
    full_env.pop("AGW_VCAN_INSIDE", None)  # we are testing the outer runner
    full_env.pop("AGW_VCAN_MODE", None)
    if env:
        full_env.update(env)
    return subprocess.run([RUNNER, *args], cwd=cwd, env=full_env, capture_output=True,
                          timeout=timeout, input=input_bytes)


def host_has_can() -> bool:
    try:
        socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW).close()
        return True
    except OSError:
        return False


def guests_of(runner_pid: int) -> list[int]:
    """Pids of processes still running a guest of the vcan-run with that pid."""
    tag = f"umid=agw-vcan-{runner_pid}-".encode()
    pids = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                if tag in (d / "cmdline").read_bytes():
                    pids.append(int(d.name))
            except OSError:
                pass
    return pids


def test_status_output_cwd_environment_and_nesting(logdir):
    probe = "spaces and 'quotes' \"double\" $dollar `tick`\nsecond line\t\\"
    script = (
        'printf "%s" "$AGW_PROBE" > probe.env; pwd > probe.cwd; '
        'echo "$AGW_VCAN_MODE $AGW_VCAN_IFACES" > probe.mode; '
        f'{RUNNER} -- sh -c \'echo "nested:$AGW_VCAN_MODE"\'; '
        'echo to-out; echo to-err >&2; exit 7')
    p = vcan_run("--", "sh", "-c", script, cwd=logdir, env={"AGW_PROBE": probe})
    assert p.returncode == 7, p.stderr.decode()
    mode = (logdir / "probe.mode").read_text().split()
    assert mode[0] in ("host", "uml") and "vcan0" in mode[1:], mode
    assert p.stdout.decode() == f"nested:{mode[0]}\nto-out\n"
    assert p.stderr.decode().endswith("to-err\n"), p.stderr.decode()
    assert (logdir / "probe.env").read_text() == probe
    assert (logdir / "probe.cwd").read_text().strip() == str(logdir)


def test_stdout_is_byte_exact(logdir):
    # 1 MiB of random bytes (CR, LF, NUL ...) through the guest's tty: nothing may be translated.
    p = vcan_run("--", "sh", "-c", "head -c 1048576 /dev/urandom | tee data.bin", cwd=logdir)
    assert p.returncode == 0, p.stderr.decode()
    data = (logdir / "data.bin").read_bytes()
    assert len(data) == 1048576
    assert p.stdout == data


def test_missing_command_is_127(logdir):
    p = vcan_run("--", "no-such-command-agw", cwd=logdir)
    assert p.returncode == 127
    assert b"no-such-command-agw" in p.stderr


def test_timeout_kills_the_guest(logdir):
    # The reference: how long a guest that runs nothing takes to boot and stop on this host now
    # (a busy host stretches both; a constant bound would judge the host, not vcan-run).
    t0 = time.monotonic()
    assert vcan_run("--", "true", cwd=logdir).returncode == 0
    boot_and_stop_s = time.monotonic() - t0
    t0 = time.monotonic()
    proc = subprocess.Popen([RUNNER, "--timeout", "3", "--", "sleep", "600"], cwd=logdir,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    out, err = proc.communicate(timeout=BOOT_SLACK + 30)
    elapsed = time.monotonic() - t0
    assert proc.returncode == 124, err.decode()
    assert b"timeout" in err
    # The timeout counts from the start (boot included), and then the guest is stopped: the
    # 600 s command ends within the 3 s plus about one boot-and-stop of the reference.
    assert elapsed < 3 + 2 * boot_and_stop_s + 3, (elapsed, boot_and_stop_s)
    assert guests_of(proc.pid) == []


def test_sigterm_stops_the_guest_and_cleans_up(logdir):
    proc = subprocess.Popen([RUNNER, "--", "sh", "-c", "echo started; exec sleep 600"],
                            cwd=logdir, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert proc.stdout.readline() == b"started\n"
    t0 = time.monotonic()
    proc.send_signal(signal.SIGTERM)
    rc = proc.wait(timeout=30)
    assert rc in (143, -signal.SIGTERM)  # uml: vcan-run exits 143; host: CMD itself got it
    assert time.monotonic() - t0 < 5  # TERM to UML, 2 s grace, then KILL of its process group
    time.sleep(0.2)
    assert guests_of(proc.pid) == []


def test_forced_host_mode_matches_the_host_kernel(logdir):
    p = vcan_run("--mode", "host", "--", "sh", "-c", "echo $AGW_VCAN_MODE", cwd=logdir)
    if host_has_can():
        # A CAN-capable host: vcan0 is used or created (or the missing privilege is named).
        assert p.returncode == 0 and p.stdout == b"host\n" or b"CAP_NET_ADMIN" in p.stderr
    else:
        assert p.returncode == 125
        assert b"host kernel has no vcan" in p.stderr, p.stderr.decode()


@pytest.mark.parametrize("args, message", [
    ([], b"no command given"),
    (["--bogus", "true"], b"unknown option '--bogus'"),
    (["--mode", "qemu", "true"], b"bad mode 'qemu'"),
    (["--timeout", "soon", "true"], b"bad --timeout 'soon'"),
    (["--mem", "lots", "true"], b"bad --mem 'lots'"),
    (["--nice", "high", "true"], b"bad --nice 'high'"),
    (["--rw", "/no/such/dir", "--mode", "uml", "true"], b"--rw /no/such/dir: no such directory"),
])
def test_usage_errors_exit_125(args, message):
    p = vcan_run(*args)
    assert p.returncode == 125
    assert message in p.stderr, p.stderr.decode()
