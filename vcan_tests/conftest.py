"""pytest fixtures for the vcan end-to-end tests (see vcan_harness.py for the building blocks)."""

import os

import pytest

import vcan_harness as h


def pytest_configure(config):
    # The test process is an observer too: on a UML guest's single vCPU its Python work must not
    # delay the program under test (which Process starts at the original nice value). Only
    # where vcan-run runs the tests (not for the runner's self-test on the host).
    if os.environ.get("AGW_VCAN_INSIDE") == "1":
        h.lower_priority()


@pytest.fixture
def vcan() -> str:
    """vcan0, present and bindable, or the test fails saying why (never skips)."""
    h.require_vcan("vcan0")
    return "vcan0"


@pytest.fixture
def logdir(request):
    """A fresh per-test log directory under the build dir."""
    return h.log_dir_for(request.node.nodeid)


@pytest.fixture(scope="module", autouse=True)
def e2e_p11_every_cyclic_frame(request):
    """After each module: every frame of an E2E-protected message (AngleData, Diagnostics) that
    any FrameCollector of the module received passes the harness's own AUTOSAR E2E P11 check —
    no ERROR (wrong CRC, length or counter). Sequence states (OKSOMELOST after a flood or a
    restart of the gateway) are reported, not judged: test_cyclic judges them on a clean run."""
    first = len(h.FrameCollector.opened)
    yield
    collectors = [c for c in h.FrameCollector.opened[first:] if c.messages()]
    if not collectors:
        return
    import gateway_harness as g  # canmatrix: only where gateway frames were received

    lines, errors = [], []
    for rx in collectors:
        for name, checker in g.p11_check_stream(rx.messages()).items():
            if sum(checker.counts.values()):
                lines.append(f"{rx.iface} {name}: {checker.counts}")
            if checker.counts["ERROR"]:
                errors.append(f"{rx.iface} {name}: {checker.counts['ERROR']} frames in ERROR, e.g. "
                              f"{checker.errors[:3]}")
    log = h.log_dir_for(f"e2e_p11_{request.module.__name__}")
    (log / "figures.txt").write_text("\n".join(lines) + "\n")
    assert not errors, "AUTOSAR E2E P11 check failed: " + "; ".join(errors)

