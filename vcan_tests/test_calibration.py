"""Values against the simulated truth (sim and replay sources, before
and after calibration), calibration over CAN with each method (seed/key, START, progress, FINISH,
result, SAVE), the restarted gateway loading the saved calibration, and the candump -L log of all
of it decoding the same with dbc-tool and canmatrix.

The truth: the sim source runs a scenario written here (the same dict gives MotionTruth, the
shaft in closed form, checked against `angle-calib simulate`); the replay source plays a CSV from
`angle-calib simulate` whose truth columns are the reference. Each AngleData frame is paired with
the gateway's timing record (the CLOCK_MONOTONIC time of the sample it carries); the unknown
sample epoch is estimated robustly (gateway_harness.estimate_epoch: holds and reversals in every
scenario make it identifiable), the zero is a circular median, and every residual is checked.
Run through scripts/vcan-run (CTest: vcan_e2e_calibration)."""

import math
import tempfile
import time
from collections import Counter
from pathlib import Path

import pytest

import gateway_harness as g
import vcan_harness as h

# ---------------------------------------------------------------------------------------------
# Scenarios (calib/io/DESIGN.md keys). The app-note sensor: magnet 45/50 mT (≈ 3.3° 2nd-harmonic
# error), offsets +30/−20 mV, gain mismatch 3 %, β 1.5°, 0.5 mV noise, Hall 20° off; sampled at
# g.TEST_SAMPLE_RATE_HZ (2 kHz, see there).

# Evaluation motion: every kind of motion the values must follow — a hold (identifies the epoch),
# constant speed, a sine sweep with reversals (speed ±720 °/s, continuous velocity at both ends),
# a hold, constant reverse speed. 8.4 s, then the final position is held.
EVAL_MOTION = {"start_deg": 0.0, "repeat": False, "segments": [
    {"type": "hold", "duration_s": 0.4},
    {"type": "constant", "duration_s": 1.0, "speed_dps": 720.0},
    {"type": "sweep", "amplitude_deg": 720.0 * 4.0 / (2 * math.pi), "period_s": 4.0,
     "cycles": 1.0, "shape": "sine"},
    {"type": "constant", "duration_s": 1.0, "speed_dps": 720.0},
    {"type": "hold", "duration_s": 0.5},
    {"type": "constant", "duration_s": 1.5, "speed_dps": -180.0},
]}
EVAL_S = 8.4

# Multipoint: a hold, 18 stairs of 20° held 0.4 s (the reference points), then constant speed.
# 20°, not 30°: the table refuses gaps over 30° between *measured* angles (SLYA036), and the
# uncalibrated sensor's ±4° error can stretch a 30° true step beyond that.
STAIRS = {"type": "stairs", "steps": 18, "step_deg": 20.0, "hold_s": 0.4, "move_s": 0.1}
# The stairs are periodic (time shifts by one step look alike), so the epoch is estimated on the
# hold / one turn / hold before them (START is sent in the second hold).
MULTIPOINT_MOTION = {"start_deg": 0.0, "repeat": False, "segments": [
    {"type": "hold", "duration_s": 0.5}, {"type": "constant", "duration_s": 1.0, "speed_dps": 360.0},
    {"type": "hold", "duration_s": 0.6}, STAIRS,
    {"type": "constant", "duration_s": 600.0, "speed_dps": 360.0},
]}

# A round magnet and larger electrical errors: what ELLIPSE (electrical only) corrects. The
# offsets stay within the 50 mV OffsetDrift limit of the uncalibrated defaults (43 mV).
ELECTRICAL_SENSOR = {
    "magnet": {"field_x_mT": 50.0, "field_y_mT": 50.0, "eccentricity_deg": 0.0},
    "bridge": {"offset_sin_v": 0.035, "offset_cos_v": -0.025, "amplitude_mismatch": 0.05,
               "beta_deg": 3.0},
}

# ---------------------------------------------------------------------------------------------
# Tolerances, and why.
#
# Angle before calibration (app-note sensor): the magnet's 2nd harmonic ≈ 3.3° plus offsets,
# mismatch and β (≈ 0.2–0.5° each in shaft degrees) and the 0.3° eccentricity: peak ≈ 4° → max
# 5°. It must also be clearly uncalibrated: p99 ≥ 2°, so that the "after" figures mean something.
UNCAL_MAX_DEG, UNCAL_MIN_P99_DEG = 5.0, 2.0
# Angle after ELLIPSE + harmonics 1–8: systematic ≈ 0.002° (calib/DESIGN.md), noise 0.5 mV per
# output ≈ 0.01° RMS, Angle quantised to 0.01°: p99 ≤ 0.05°, max ≤ 0.1°.
HARMONIC_P99_DEG, HARMONIC_MAX_DEG = 0.05, 0.1
# ELLIPSE on the round-magnet sensor: the electrical errors are all there is: same figures.
ELLIPSE_P99_DEG, ELLIPSE_MAX_DEG = 0.05, 0.1
# MULTIPOINT, 18 points 20° apart: the table interpolates the app-note sensor's 2nd (3.3°) and
# 4th-harmonic errors between nodes: (20°)²/8 · |e''| ≈ 0.18° + 0.11° worst case → max 0.4°.
MULTIPOINT_MAX_DEG = 0.4
# … and the table's slope between nodes leaves up to (20°/2)·|e''| ≈ 4 % of speed ripple.
MULTIPOINT_VEL_REL = 0.08
# The zero (circular median of angle − shaft): the scenarios mount the magnet at 0°, the default
# zero is 0, and no error term has a mean beyond ~0.5°: |zero| ≤ 2°. A 180° flip fails here.
ZERO_MAX_DEG = 2.0
# Velocity (tracking filter, ωn = 2π·20 Hz, ζ = 0.707): lag 2ζa/ωn = 0.0113 s · |a|, 0.5 °/s
# steps, ≈ 0.15 °/s noise; checked where the truth's acceleration stayed ≤ 2000 °/s² for 0.3 s
# (settling after a velocity step is ≈ 4/(ζωn) = 45 ms). Uncalibrated, the angle's speed differs
# from the shaft's by the slope of its error: 45/50 mT ellipse dθ/dφ ∈ [0.9, 1.11] (11 %), plus
# offsets (36 mV / 1.98 V: 1.8 %), mismatch (3 %) and β (1.5°: 2.6 %): ≤ 18.5 % → 20 %.
VEL_LAG_S, VEL_ABS = 0.012, 2.0
VEL_REL_UNCAL, VEL_REL_CAL = 0.20, 0.01
VEL_MAX_ACCEL = 2000.0
# A calibration swap is such a velocity step: the filter carries its (uncalibrated, up to 18.5 %
# off) speed into the calibrated angle and settles in ≈ 45 ms of sample time. END_OF_RESULTS
# leaves before the sampling tick that installs the calibration, so the "after" windows check the
# velocity from 0.1 s (sample time) after their first frame; the angle from that first frame.
SWAP_SETTLE_S = 0.1


# ---------------------------------------------------------------------------------------------
# Fixtures: one python-can collector and one candump -L for the whole module.


@pytest.fixture(scope="module")
def log():
    h.require_vcan("vcan0")
    return h.log_dir_for("test_calibration")


@pytest.fixture(scope="module")
def bus(log):
    with h.Candump(log, "vcan0") as dump, h.FrameCollector("vcan0") as rx:
        yield rx, dump


STATE: dict = {}  # results handed from one test to the next (run in file order)
RUNNING: list = []  # gateways started by the current test


@pytest.fixture(autouse=True)
def no_gateway_left_behind():
    """A failed test must not leave its gateway on vcan0 for the next one."""
    yield
    while RUNNING:
        RUNNING.pop().gw.kill()


class Run:
    """One gateway run: frames received from its start on, decoded and paired afterwards."""

    def __init__(self, rx, log, name, scenario=None, settings=None, store=None, replay=None):
        self.rx, self.log, self.name = rx, log, name
        self.db = g.dbc()
        s = {"sim": {"scenario": str(scenario)}} if scenario else {}
        if replay:
            s = {"source": {"kind": "replay"}, "replay": {"path": str(replay), "on_end": "stop"}}
        for k, v in (settings or {}).items():
            s.setdefault(k, {}).update(v)
        self.mark = rx.mark()
        self.gw = g.Gateway(log, name=name, settings=s, store=store)
        RUNNING.append(self)
        self.first = self.gw.wait_first_frame(rx, self.mark)
        self.client = g.CalClient(rx, self.gw.secret)
        self.rc = None

    def sleep_until(self, seconds_after_first: float) -> None:
        time.sleep(max(0.0, self.first.timestamp + seconds_after_first - time.time()))

    def stop(self, expect_exit: bool = False, timeout: float = 30.0) -> None:
        if expect_exit:
            self.rc = self.gw.proc.wait(timeout)
        else:
            self.rc, _ = self.gw.stop()
        self.gw.close()
        self.rx.drain()  # every frame it sent, also when this observer runs late
        msgs = self.rx.messages(None, self.mark)
        self.angle_msgs = [m for m in msgs if m.arbitration_id == self.db.id("AngleData")]
        self.diag_msgs = [m for m in msgs if m.arbitration_id == self.db.id("Diagnostics")]
        self.frames = g.decode_angle_frames(self.angle_msgs)
        self.records = self.gw.records()
        self.paired = g.pair_with_records(self.frames, self.records)
        assert self.rc == 0, f"{self.name}: exit status {self.rc}:\n{self.gw.log()}"
        assert self.paired >= 0.99 * len(self.frames), (
            f"{self.name}: only {self.paired} of {len(self.frames)} frames have a timing record")

    def diag_flags(self) -> Counter:
        """How many Diagnostics frames had each flag set."""
        flags = Counter()
        for m in self.diag_msgs:
            v = self.db.decode(m.arbitration_id, m.data)
            for k in ("RadiusOutOfRange", "OffsetDrift", "HallMismatch", "Saturated", "SensorStale",
                      "CalibrationInvalid", "TxOverflow", "DiagnosticBand", "SignalStuck"):
                if v[k]:
                    flags[k] += 1
            if v["CanErrorState"]:
                flags["CanErrorState"] += 1
        return flags

    def flags_since(self, mark: int) -> Counter:
        saved = self.diag_msgs if hasattr(self, "diag_msgs") else None
        self.diag_msgs = [m for m in self.rx.messages(None, mark)
                          if m.arbitration_id == self.db.id("Diagnostics")]
        flags = self.diag_flags()
        if saved is not None:
            self.diag_msgs = saved
        return flags

    def statuses(self) -> Counter:
        return Counter(f.status for f in self.frames)


def check_values(run: Run, truth, epoch: int, label: str, max_deg: float,
                 p99_deg: float | None = None, vel_rel: float = VEL_REL_CAL,
                 select=None, speed: float = 1.0, min_p99: float | None = None,
                 min_velocity_share: float = 0.5, velocity_settle_s: float = 0.0):
    """Angle, Turns (as the multi-turn position) and Velocity against the truth; the velocity
    from `velocity_settle_s` (sample time) after the first selected frame."""
    r = g.residuals(run.frames, truth, epoch, speed, select=select)
    g.report(run.log, f"{label}: {r.describe()}")
    assert abs(r.zero_deg) <= ZERO_MAX_DEG, f"{label}: zero {r.zero_deg:+.2f}° (wrong zero or flip)"
    assert r.peak <= max_deg, f"{label}: {r.describe()}"
    if p99_deg is not None:
        assert r.p99 <= p99_deg, f"{label}: {r.describe()}"
    if min_p99 is not None:
        assert r.p99 >= min_p99, f"{label}: error p99 {r.p99:.3f}° — not the uncalibrated sensor?"
    # Turns: 360·Turns + Angle follows the continuous shaft angle; a wrong turn count is 360° off.
    worst_pos = max(abs(x) for x in r.position)
    assert worst_pos <= max_deg + 0.02, (
        f"{label}: multi-turn position (360·Turns + Angle) off by up to {worst_pos:.2f}°")
    # Velocity where the truth's acceleration has been bounded for 0.3 s.
    checked, bad = 0, []
    settled_from = min((truth.t(i) for _, i in r.frames), default=0.0) + velocity_settle_s
    for (f, i), (dv, v, _) in zip(r.frames, r.velocity):
        a = truth.max_acceleration(i, 0.3, 0.0)
        if a > VEL_MAX_ACCEL or truth.t(i) < settled_from:
            continue
        checked += 1
        tol = VEL_ABS + vel_rel * abs(v) + VEL_LAG_S * a
        if abs(dv) > tol:
            bad.append((round(truth.t(i), 3), round(v, 1), f.velocity, round(tol, 1)))
    g.report(run.log, f"{label}: velocity checked in {checked} frames, {len(bad)} outside tolerance")
    assert checked >= min_velocity_share * len(r.frames), (
        f"{label}: velocity checked in only {checked} of {len(r.frames)} frames")
    assert not bad, f"{label}: velocity (t, truth, frame, tol) outside tolerance: {bad[:10]}"
    return r


def in_eval_window(truth, t_max: float = EVAL_S):
    return lambda f, i: truth.t(i) <= t_max


# ---------------------------------------------------------------------------------------------


def test_motion_model_matches_the_simulator(log):
    # MotionTruth (the tests' truth for the sim source) is a port of calib/sim/src/motion.cpp:
    # it must equal the simulator's own truth columns exactly, sample by sample.
    scenario = g.scenario_file(log, "eval-check", EVAL_MOTION, sample_rate_hz=1000.0)
    tmp = Path(tempfile.mkdtemp())
    truth = g.Truth(g.simulate(scenario, tmp / "eval.csv"))
    model = g.MotionTruth(EVAL_MOTION, rate=1000.0)
    assert abs(truth.rows - EVAL_S * 1000) <= 1, truth.rows  # one pass (the end sample or not)
    worst = max(abs(truth.shaft(i) - model.shaft(i)) + abs(truth.velocity(i) - model.velocity(i))
                for i in range(0, truth.rows, 3))
    assert worst < 1e-9, f"MotionTruth differs from angle-calib simulate by {worst}"
    assert all(abs(truth.t(i) - model.t(i)) < 1e-12 for i in range(0, truth.rows, 97))


def run_eval(rx, log, name, store=None, replay_csv=None):
    scenario = None if replay_csv else g.scenario_file(log, name, EVAL_MOTION)
    run = Run(rx, log, name, scenario=scenario, store=store, replay=replay_csv)
    if replay_csv:
        run.stop(expect_exit=True, timeout=EVAL_S + 30)  # on_end = "stop": exit 0 at the end
    else:
        run.sleep_until(EVAL_S + 0.3)
        run.stop()
    return run


def replay_file(log) -> tuple[Path, g.Truth]:
    if "replay" not in STATE:
        scenario = g.scenario_file(log, "eval-replay", EVAL_MOTION)
        csv = g.simulate(scenario, log / "eval-replay.csv")
        STATE["replay"] = (csv, g.Truth(csv))
    return STATE["replay"]


def check_clean_uncalibrated(run: Run, truth, epoch: int, label: str) -> None:
    """Statuses and flags of an uncalibrated run of a fault-free scenario."""
    odd = [(round(truth.t(i), 3), f.status) for f in run.frames if f.status != "NOT_CALIBRATED"
           for i in [g.truth_row(f, truth, epoch)] if i is not None]
    g.report(run.log, f"{label}: frames not NOT_CALIBRATED at truth t (s): {odd}")
    # Uncalibrated, the calibrated offsets are the defaults (0) and the sensor's are 36 mV away:
    # the online estimate crosses the 50 mV OffsetDrift limit once while it settles, when the
    # shaft starts turning after the first hold (seen at t ≈ 0.55 s, i.e. 0.15 s after the
    # start; reported to the gateway engineers). Tolerated: DEGRADED for ≤ 10 frames then, with
    # OffsetDrift only. Any other status, flag or time is wrong.
    assert set(run.statuses()) <= {"NOT_CALIBRATED", "DEGRADED"}, run.statuses()
    assert run.statuses()["DEGRADED"] <= 10, run.statuses()
    assert all(0.4 <= t <= 1.0 for t, _ in odd), odd
    assert set(run.diag_flags()) <= {"OffsetDrift"}, f"flags raised in a clean run: {run.diag_flags()}"


def test_sim_values_uncalibrated(bus, log):
    rx, _ = bus
    run = run_eval(rx, log, "sim-uncalibrated")
    truth = g.MotionTruth(EVAL_MOTION)
    epoch, cost = g.estimate_epoch(run.frames, truth)
    g.report(log, f"sim uncalibrated: statuses {dict(run.statuses())}, Diagnostics flags "
             f"{dict(run.diag_flags())}, epoch fit cost {cost:.3f}°")
    check_clean_uncalibrated(run, truth, epoch, "sim uncalibrated")
    check_values(run, truth, epoch, "sim, uncalibrated", UNCAL_MAX_DEG, vel_rel=VEL_REL_UNCAL,
                 select=in_eval_window(truth), min_p99=UNCAL_MIN_P99_DEG)
    # The same checks fail for a wrong direction or a 180° flip of the frames' angle.
    for sign, flip in ((-1.0, 0.0), (1.0, 180.0)):
        r = g.residuals(run.frames, truth, epoch, sign=sign, flip_deg=flip,
                        select=in_eval_window(truth))
        assert abs(r.zero_deg) > ZERO_MAX_DEG or r.peak > UNCAL_MAX_DEG, (sign, flip, r.describe())


def test_replay_values_uncalibrated(bus, log):
    rx, _ = bus
    csv, truth = replay_file(log)
    run = run_eval(rx, log, "replay-uncalibrated", replay_csv=csv)
    epoch, cost = g.estimate_epoch(run.frames, truth)
    g.report(log, f"replay uncalibrated: statuses {dict(run.statuses())}, Diagnostics flags "
             f"{dict(run.diag_flags())}, epoch fit cost {cost:.3f}°")
    check_clean_uncalibrated(run, truth, epoch, "replay uncalibrated")
    check_values(run, truth, epoch, "replay, uncalibrated", UNCAL_MAX_DEG, vel_rel=VEL_REL_UNCAL,
                 select=lambda f, i: f.status == "NOT_CALIBRATED", min_p99=UNCAL_MIN_P99_DEG)


ALL_PARAMETERS = list(range(13)) + list(range(32, 80))  # 12: DBC_REVISION


def read_all_parameters(client: g.CalClient) -> dict[int, int | float]:
    return {i: client.read_parameter(i) for i in ALL_PARAMETERS}


def fit_results(run: Run, mark: int) -> tuple:
    """Waits for END_OF_RESULTS; returns it and the result frames before it."""
    c = run.client
    end_of_results = g.dbc().choice_value("CalResponse", "ResultIndex", "END_OF_RESULTS")
    run.rx.wait_for(
        lambda m: m.arbitration_id == c.rsp_id and m.data[0] == 241 and m.data[3] == end_of_results,
        timeout=60, since=mark, what="CALIBRATION_RESULT END_OF_RESULTS")
    results = [x for x in c.responses(mark, unasked=True) if x.command == 241]
    return results[-1], results[:-1]


def calibrate(run: Run, method: str, revolutions: int, points=None) -> dict:
    """Unlock with seed/key, START_CALIBRATION, (ADD_POINTs, FINISH), wait for the result;
    checks the progress frames, the responses and the result figures' shape. Returns them."""
    c = run.client
    unlock = c.unlock()
    assert unlock.security_state == "UNLOCKED"
    mark = run.rx.mark()
    t_start = time.time()
    r = c.command("START_CALIBRATION", Method=method, Revolutions=revolutions, HarmonicOrders=0)
    assert (r.result, r.cal_state) == ("ACK", "COLLECTING"), r
    added = []
    if points is not None:
        added = points(run)
        r = c.command("FINISH")
        assert (r.result, r.cal_state) == ("ACK", "FITTING"), r
    end, results = fit_results(run, mark)  # raises on time-out
    t_fit = time.time()
    progress = [x for x in c.responses(mark, unasked=True) if x.command == 240]
    assert end.named["ResultIndex"] == "END_OF_RESULTS", (end, results)
    assert (end.result, end["ResultCount"]) == ("ACK", len(results)), (end, results)
    figures = {x.named["ResultIndex"]: x["ResultValue"] for x in results}
    g.report(run.log, f"{method}: Diagnostics flags so far {dict(run.flags_since(mark))}")
    g.report(run.log, f"{method}: {len(progress)} progress frames "
             f"({progress[0]['Progress'] if progress else '-'}% … "
             f"{progress[-1]['Progress'] if progress else '-'}%), result: "
             + ", ".join(f"{k} {v:.4g}" for k, v in figures.items()))
    assert all(x.result == "ACK" for x in results), [x for x in results if x.result != "ACK"]
    assert results[-1].cal_state == "FITTED", results[-1]
    assert len(figures) == len(results), "a figure was sent twice"
    assert figures["METHOD"] == g.dbc().choice_value("CalCommand", "Method", method)
    assert progress, "no CALIBRATION_PROGRESS frames"
    pct = [x["Progress"] for x in progress]
    assert pct == sorted(pct) and pct[-1] == 100, f"Progress not rising to 100: {pct}"
    assert all(x.cal_state == "COLLECTING" for x in progress[:-1])
    if method == "MULTIPOINT":
        pts = [x["CollectedPoints"] for x in progress]
        assert pts == sorted(pts) and pts[-1] == len(added), pts
        # Progress is the share of 12 points (gateway/commands/DESIGN.md), capped at 100 %.
        assert all(x["Progress"] == min(100, x["CollectedPoints"] * 100 // 12) for x in progress)
    else:
        revs = [x["CollectedRevolutions"] for x in progress]
        assert revs == sorted(revs) and revs[-1] >= revolutions - 0.01, revs
    # AngleData says CALIBRATING while collecting.
    during = [f for f in g.decode_angle_frames(run.rx.messages(
        lambda m: m.arbitration_id == run.db.id("AngleData"), mark))
        if t_start + 0.2 < f.rx_ts < progress[-1].msg.timestamp - 0.1]
    # DEGRADED outranks CALIBRATING: tolerated only while the sole flag raised is OffsetDrift
    # (the uncalibrated app-note sensor under stop-and-go motion trips the online offset
    # estimate; reported to the gateway engineers).
    allowed = {"CALIBRATING"}
    flags = run.flags_since(mark)
    if set(flags) == {"OffsetDrift"}:
        allowed.add("DEGRADED")
    statuses = Counter(f.status for f in during)
    assert during and set(statuses) <= allowed, (statuses, flags)
    return dict(t_start=t_start, t_fit=t_fit, figures=figures, progress=progress, added=added)


def amplitude_ratio_ok(ratio: float, mismatch: float) -> bool:
    """The DBC does not say which way AMPLITUDE_RATIO divides: A_sin/A_cos = 1/(1 − k) or
    A_cos/A_sin = 1 − k are both accepted (within 0.002: the fit is good to ~1e-4)."""
    return min(abs(ratio - 1.0 / (1.0 - mismatch)), abs(ratio - (1.0 - mismatch))) < 0.002


def save(run: Run) -> None:
    r = run.client.command("SAVE", timeout=10)
    assert (r.result, r.cal_state) == ("ACK", "SAVED"), r


def test_calibration_harmonic_constant_speed(bus, log):
    rx, _ = bus
    run = Run(rx, log, "cal-harmonic", scenario=g.scenario_file(log, "cal-harmonic", g.CAL_MOTION))
    run.sleep_until(2.5)  # 0.5 s hold + 2 s (two turns) uncalibrated
    cal = calibrate(run, "HARMONIC_CONSTANT_SPEED", 3)
    f = cal["figures"]
    # The fit's electrical figures are the simulated sensor's (app-note: +30/−20 mV, 1 − 3 %,
    # 1.5°); the ellipse fit is good to ≈ 0.01 mV on a full circle: 1 mV / 0.002 / 0.05° allowed.
    assert abs(f["OFFSET_SIN_MV"] - 30.0) < 1.0 and abs(f["OFFSET_COS_MV"] + 20.0) < 1.0, f
    assert amplitude_ratio_ok(f["AMPLITUDE_RATIO"], 0.03) and abs(f["BETA_DEG"] - 1.5) < 0.05, f
    assert f["ARC_COVERAGE_DEG"] >= 350 and f["RMS_ANGLE_RESIDUAL_DEG"] < 0.05, f
    time.sleep(2.0)  # two turns with the new calibration (in use before SAVE)
    save(run)
    time.sleep(1.0)
    params = read_all_parameters(run.client)
    run.stop()
    truth = g.MotionTruth(g.CAL_MOTION)
    epoch, _ = g.estimate_epoch([x for x in run.frames if x.rx_ts < cal["t_start"]], truth)
    before = check_values(run, truth, epoch, "HARMONIC before", UNCAL_MAX_DEG, vel_rel=VEL_REL_UNCAL,
                          select=lambda x, i: x.rx_ts < cal["t_start"] and x.status == "NOT_CALIBRATED"
                          and truth.t(i) >= 0.6, min_p99=UNCAL_MIN_P99_DEG)
    after = check_values(run, truth, epoch, "HARMONIC after", HARMONIC_MAX_DEG, HARMONIC_P99_DEG,
                         select=lambda x, i: x.rx_ts > cal["t_fit"],
                         velocity_settle_s=SWAP_SETTLE_S)
    g.report(log, f"HARMONIC_CONSTANT_SPEED: angle error max {before.peak:.3f}° → {after.peak:.3f}°, "
             f"p99 {before.p99:.3f}° → {after.p99:.3f}°")
    statuses = Counter(x.status for x, _ in after.frames)
    assert set(statuses) == {"OK"}, statuses
    assert params[0] == 1.0 and params[8] == 1.0 and params[9] == 8.0, params  # valid, harmonic, 8
    assert [params[32 + k] for k in range(8)] == [1, 2, 3, 4, 5, 6, 7, 8], params
    assert params[11] >= 1  # STORE_GENERATION
    STATE["harmonic"] = dict(store=run.gw.store, params=params)


def restarted(log, key) -> dict:
    if key not in STATE:
        pytest.fail(f"no saved {key} calibration: its calibration test failed")
    return STATE[key]


def check_loaded(run: Run, saved: dict) -> None:
    params = read_all_parameters(run.client)
    diff = {i: (saved["params"][i], params[i]) for i in ALL_PARAMETERS if params[i] != saved["params"][i]}
    assert not diff, f"READ_PARAMETER after restart differs (index: saved, now): {diff}"
    # Diagnostics: the stored file was loaded cleanly.
    d = run.rx.wait_for(lambda m: m.arbitration_id == run.db.id("Diagnostics"), 2.0,
                        since=run.mark, what="Diagnostics")
    assert run.db.decode(d.arbitration_id, d.data)["CalibrationInvalid"] == 0


def test_sim_values_after_calibration_restart(bus, log):
    rx, _ = bus
    saved = restarted(log, "harmonic")
    scenario = g.scenario_file(log, "sim-calibrated", EVAL_MOTION)
    run = Run(rx, log, "sim-calibrated", scenario=scenario, store=saved["store"])
    check_loaded(run, saved)
    run.sleep_until(EVAL_S + 0.3)
    run.stop()
    truth = g.MotionTruth(EVAL_MOTION)
    epoch, _ = g.estimate_epoch(run.frames, truth)
    g.report(log, f"sim calibrated (restart): statuses {dict(run.statuses())}, Diagnostics flags "
             f"{dict(run.diag_flags())}")
    assert set(run.statuses()) == {"OK"}, run.statuses()
    assert not run.diag_flags(), f"flags raised in a clean run: {run.diag_flags()}"
    check_values(run, truth, epoch, "sim, calibrated", HARMONIC_MAX_DEG, HARMONIC_P99_DEG,
                 select=in_eval_window(truth))
    for sign, flip in ((-1.0, 0.0), (1.0, 180.0)):
        r = g.residuals(run.frames, truth, epoch, sign=sign, flip_deg=flip,
                        select=in_eval_window(truth))
        assert abs(r.zero_deg) > ZERO_MAX_DEG or r.peak > HARMONIC_MAX_DEG, (sign, flip)


def test_replay_values_after_calibration(bus, log):
    rx, _ = bus
    saved = restarted(log, "harmonic")
    csv, truth = replay_file(log)
    run = run_eval(rx, log, "replay-calibrated", store=saved["store"], replay_csv=csv)
    epoch, _ = g.estimate_epoch(run.frames, truth)
    g.report(log, f"replay calibrated: statuses {dict(run.statuses())}, Diagnostics flags "
             f"{dict(run.diag_flags())}")
    check_values(run, truth, epoch, "replay, calibrated", HARMONIC_MAX_DEG, HARMONIC_P99_DEG,
                 select=lambda f, i: f.status == "OK")
    ok = run.statuses()["OK"]
    assert ok >= 0.95 * EVAL_S / 0.01, run.statuses()


def test_calibration_ellipse(bus, log):
    rx, _ = bus
    scenario = g.scenario_file(log, "cal-ellipse", g.CAL_MOTION, extra=ELECTRICAL_SENSOR)
    run = Run(rx, log, "cal-ellipse", scenario=scenario)
    run.sleep_until(2.5)
    cal = calibrate(run, "ELLIPSE", 1)
    f = cal["figures"]
    assert abs(f["OFFSET_SIN_MV"] - 35.0) < 1.0 and abs(f["OFFSET_COS_MV"] + 25.0) < 1.0, f
    assert amplitude_ratio_ok(f["AMPLITUDE_RATIO"], 0.05) and abs(f["BETA_DEG"] - 3.0) < 0.05, f
    time.sleep(2.0)
    save(run)
    params = read_all_parameters(run.client)
    run.stop()
    truth = g.MotionTruth(g.CAL_MOTION)
    epoch, _ = g.estimate_epoch([x for x in run.frames if x.rx_ts < cal["t_start"]], truth)
    before = check_values(run, truth, epoch, "ELLIPSE before", UNCAL_MAX_DEG, vel_rel=VEL_REL_UNCAL,
                          select=lambda x, i: x.rx_ts < cal["t_start"] and truth.t(i) >= 0.6,
                          min_p99=1.0)
    after = check_values(run, truth, epoch, "ELLIPSE after", ELLIPSE_MAX_DEG, ELLIPSE_P99_DEG,
                         select=lambda x, i: x.rx_ts > cal["t_fit"],
                         velocity_settle_s=SWAP_SETTLE_S)
    g.report(log, f"ELLIPSE: angle error max {before.peak:.3f}° → {after.peak:.3f}°, "
             f"p99 {before.p99:.3f}° → {after.p99:.3f}°")
    assert params[8] == 0.0 and params[9] == 0.0, params  # mechanical none
    # Restart: the saved calibration is loaded, the error stays low, Status OK.
    run2 = Run(rx, log, "cal-ellipse-restart", scenario=scenario, store=run.gw.store)
    check_loaded(run2, dict(params=params))
    run2.sleep_until(2.5)
    run2.stop()
    epoch2, _ = g.estimate_epoch(run2.frames, truth)
    check_values(run2, truth, epoch2, "ELLIPSE restarted", ELLIPSE_MAX_DEG, ELLIPSE_P99_DEG,
                 select=lambda x, i: truth.t(i) >= 0.6)
    assert set(run2.statuses()) == {"OK"}, run2.statuses()


def add_stair_points(run: Run) -> list[float]:
    """ADD_POINT at each of the stair holds, with the truth angle of that hold as the
    reference. A hold is recognised from the frames (the angle still within 0.05° over 50 ms
    of frames) and matched to the nearest truth hold angle (errors ≤ 5° ≪ 20° spacing)."""
    holds = [(STAIRS["step_deg"] * (k + 1)) % 360.0 for k in range(STAIRS["steps"])]
    added, done = [], set()
    angle_id = run.db.id("AngleData")
    deadline = time.time() + 1.0 + STAIRS["steps"] * (STAIRS["hold_s"] + STAIRS["move_s"]) + 10
    mark = run.rx.mark()
    while len(done) < len(holds):
        assert time.time() < deadline, f"only {len(done)} stair holds seen: {sorted(done)}"
        time.sleep(0.05)
        frames = g.decode_angle_frames(run.rx.messages(lambda m: m.arbitration_id == angle_id, mark)[-6:])
        if len(frames) < 6 or any(f.angle is None for f in frames):
            continue
        angles = [f.angle for f in frames]
        if max(abs(g.wrap180(a - angles[-1])) for a in angles) > 0.05:
            continue
        k = min(range(len(holds)), key=lambda j: abs(g.wrap180(holds[j] - angles[-1])))
        if k in done or abs(g.wrap180(holds[k] - angles[-1])) > 5.0:
            continue
        r = run.client.command("ADD_POINT", ReferenceAngle=holds[k])
        assert (r.result, r.cal_state) == ("ACK", "COLLECTING"), (k, r)
        done.add(k)
        added.append(holds[k])
    return added


def test_calibration_multipoint(bus, log):
    rx, _ = bus
    scenario = g.scenario_file(log, "cal-multipoint", MULTIPOINT_MOTION)
    run = Run(rx, log, "cal-multipoint", scenario=scenario)
    run.sleep_until(1.6)  # in the second hold
    cal = calibrate(run, "MULTIPOINT", 0, points=add_stair_points)
    assert cal["figures"]["POINT_COUNT"] == STAIRS["steps"], cal["figures"]
    stairs_end = 2.1 + STAIRS["steps"] * (STAIRS["hold_s"] + STAIRS["move_s"])
    run.sleep_until(stairs_end + 2.5)
    save(run)
    params = read_all_parameters(run.client)
    run.stop()
    truth = g.MotionTruth(MULTIPOINT_MOTION)
    epoch, _ = g.estimate_epoch([x for x in run.frames if x.rx_ts < cal["t_start"]], truth)
    # Before: the stair holds' angles, uncalibrated (the frames during collection).
    before = g.residuals(run.frames, truth, epoch, select=lambda x, i: x.rx_ts < cal["t_start"]
                         or (x.status in ("CALIBRATING", "DEGRADED") and truth.velocity(i) == 0.0))
    after = check_values(run, truth, epoch, "MULTIPOINT after", MULTIPOINT_MAX_DEG,
                         vel_rel=MULTIPOINT_VEL_REL, select=lambda x, i: x.rx_ts > cal["t_fit"] and truth.t(i) > stairs_end + 0.3)
    g.report(log, f"MULTIPOINT: {before.describe('before (at the holds)')}")
    g.report(log, f"MULTIPOINT: angle error max {before.peak:.3f}° → {after.peak:.3f}°, "
             f"p99 {before.p99:.3f}° → {after.p99:.3f}°")
    assert before.p99 >= UNCAL_MIN_P99_DEG and before.peak > 2 * after.peak
    assert params[8] == 2.0 and params[10] == STAIRS["steps"], params  # a table of the points
    run2 = Run(rx, log, "cal-multipoint-restart", scenario=scenario, store=run.gw.store)
    check_loaded(run2, dict(params=params))
    run2.sleep_until(stairs_end + 2.5)
    run2.stop()
    epoch2, _ = g.estimate_epoch(run2.frames, truth)
    # From t = 0: the stairs' 18 moves of 0.1 s (9 s) leave the velocity checkable (acceleration
    # bounded for 0.3 s) in only ≈ 40 % of the frames, the holds and turns around them.
    check_values(run2, truth, epoch2, "MULTIPOINT restarted", MULTIPOINT_MAX_DEG,
                 vel_rel=MULTIPOINT_VEL_REL, select=lambda x, i: truth.t(i) >= 0.0,
                 min_velocity_share=0.3)
    assert set(run2.statuses()) == {"OK"}, run2.statuses()


# ---------------------------------------------------------------------------------------------
# Self-calibration on a real drive (HARMONIC_CONSTANT_SPEED is the fit with the motion model).

# A drive speeding up: a hold and 1 s at 540 °/s (the epoch, uncalibrated values), then the speed
# rises by 60 °/s² for 10 s, then stays at 1140 °/s. START goes out early in the ramp, so the 4
# revolutions collected (≈ 2.3 s) see the speed rise by ≈ ±10 % around its mean, the target case
# of the self-calibration: the constant-speed model leaves ≈ 1° there (README §7 accuracy table),
# far above the checks below. The recording runs 18 s whatever the host's load delays: the
# calibrated frames after the fit are many seconds of it.
RAMP_ACCEL_DPS2 = 60.0
RAMP_MOTION = {"start_deg": 0.0, "repeat": False, "segments": [
    {"type": "hold", "duration_s": 0.4},
    {"type": "constant", "duration_s": 1.0, "speed_dps": 540.0},
    {"type": "drive", "duration_s": 10.0, "start_speed_dps": 540.0,
     "end_speed_dps": 540.0 + RAMP_ACCEL_DPS2 * 10.0},
    {"type": "constant", "duration_s": 6.0, "speed_dps": 540.0 + RAMP_ACCEL_DPS2 * 10.0},
    {"type": "hold", "duration_s": 0.5},
]}
RAMP_S = 17.9
RAMP_REVOLUTIONS = 4
# The fit's trend speeds against the physics of the ramp: end² − start² = 2·a·travel, so the
# speed gain over the run is 2·a·travel / (start + end). The unit tests find the trend speeds to
# ≈ 1 °/s on the 10 kHz simulator; 2 kHz and 4 revolutions here: 5 °/s.
RAMP_SPEED_TOL_DPS = 5.0


def test_self_calibration_on_a_replayed_speed_ramp(bus, log):
    rx, _ = bus
    scenario = g.scenario_file(log, "cal-ramp", RAMP_MOTION)
    csv = g.simulate(scenario, log / "cal-ramp.csv")
    truth = g.Truth(csv)
    run = Run(rx, log, "cal-ramp", replay=csv)
    run.sleep_until(1.6)  # in the ramp (the first frame comes with the first samples)
    cal = calibrate(run, "HARMONIC_CONSTANT_SPEED", RAMP_REVOLUTIONS)
    f = cal["figures"]
    run.stop(expect_exit=True, timeout=RAMP_S + 30)  # on_end = "stop": exit 0 at the end
    # The verdict and the motion the fit saw: the ramp, no ripple, nothing unexplained.
    assert f["QUALITY"] == 0, f  # GOOD
    assert f["MOTION_WARNINGS"] == 0 and f["RIPPLE_TONE_COUNT"] == 0, f
    assert RAMP_REVOLUTIONS <= f["REVOLUTIONS"] < RAMP_REVOLUTIONS + 0.1, f
    v0, v1 = f["START_SPEED_DPS"], f["END_SPEED_DPS"]
    gain = 2.0 * RAMP_ACCEL_DPS2 * 360.0 * f["REVOLUTIONS"] / (v0 + v1)
    g.report(log, f"self-calibration on the ramp: trend {v0:.1f} → {v1:.1f} °/s, gain "
             f"{v1 - v0:.1f} °/s (physics: {gain:.1f}), mean {f['MEAN_SPEED_DPS']:.1f} °/s, "
             f"unexplained {f['UNEXPLAINED_RMS_DEG']:.4f}°, leakage {f['LEAKAGE_ESTIMATE_DEG']:.4f}°")
    assert 540.0 <= v0 < v1 <= 540.0 + RAMP_ACCEL_DPS2 * 10.0, f
    assert abs((v1 - v0) - gain) <= RAMP_SPEED_TOL_DPS, (v1 - v0, gain, f)
    assert v0 < f["MEAN_SPEED_DPS"] < v1, f
    assert (f["MIN_SPEED_DPS"], f["MAX_SPEED_DPS"]) == pytest.approx((v0, v1), abs=RAMP_SPEED_TOL_DPS)
    assert f["UNEXPLAINED_RMS_DEG"] < 0.002 and f["LEAKAGE_ESTIMATE_DEG"] < 0.005, f
    assert f["RMS_ANGLE_RESIDUAL_DEG"] < 0.05, f
    # The angle afterwards, on the rest of the ramp, against the recording's truth columns.
    epoch, _ = g.estimate_epoch([x for x in run.frames if x.rx_ts < cal["t_start"]], truth)
    before = check_values(run, truth, epoch, "ramp before", UNCAL_MAX_DEG, vel_rel=VEL_REL_UNCAL,
                          select=lambda x, i: x.rx_ts < cal["t_start"] and x.status == "NOT_CALIBRATED"
                          and truth.t(i) >= 0.6, min_p99=UNCAL_MIN_P99_DEG,
                          min_velocity_share=0.3)
    after = check_values(run, truth, epoch, "ramp after", HARMONIC_MAX_DEG, HARMONIC_P99_DEG,
                         select=lambda x, i: x.rx_ts > cal["t_fit"],
                         velocity_settle_s=SWAP_SETTLE_S)
    g.report(log, f"self-calibration on the ramp: angle error max {before.peak:.3f}° → "
             f"{after.peak:.3f}°, p99 {before.p99:.3f}° → {after.p99:.3f}°")
    assert len(after.frames) >= 300, "less than 3 s of calibrated frames"
    statuses = Counter(x.status for x, _ in after.frames)
    assert set(statuses) == {"OK"}, statuses


# A stop in the middle of the collection: the self-calibration refuses it (it cannot tell a stop
# from sensor error), says why, and leaves the gateway as it was (uncalibrated).
STOP_MOTION = {"start_deg": 0.0, "repeat": False, "segments": [
    {"type": "hold", "duration_s": 0.5},
    {"type": "constant", "duration_s": 2.0, "speed_dps": 720.0},
    {"type": "hold", "duration_s": 0.6},
    {"type": "constant", "duration_s": 600.0, "speed_dps": 720.0},
]}


def test_self_calibration_refuses_a_stop_with_its_reason(bus, log):
    rx, _ = bus
    db = g.dbc()
    run = Run(rx, log, "cal-stop", scenario=g.scenario_file(log, "cal-stop", STOP_MOTION))
    run.sleep_until(1.5)  # 1 s (2 revolutions) of turning left before the stop
    c = run.client
    assert c.unlock().security_state == "UNLOCKED"
    mark = rx.mark()
    r = c.command("START_CALIBRATION", Method="HARMONIC_CONSTANT_SPEED", Revolutions=3,
                  HarmonicOrders=0)
    assert (r.result, r.cal_state) == ("ACK", "COLLECTING"), r
    end, results = fit_results(run, mark)
    figures = {x.named["ResultIndex"]: x["ResultValue"] for x in results}
    g.report(log, "self-calibration with a stop: " + ", ".join(
        f"{x.named['ResultIndex']} {x['ResultValue']:.4g}" for x in results) + f"; {end.result}")
    assert (end.result, end["ResultCount"]) == ("NACK_FIT_FAILED", len(results)), (end, results)
    assert all(x.result == "NACK_FIT_FAILED" and x.cal_state == "IDLE" for x in results), results
    indices = [db.choice_value("CalResponse", "ResultIndex", x.named["ResultIndex"]) for x in results]
    assert indices == sorted(set(indices)), f"figures not ascending or twice: {indices}"
    assert figures["METHOD"] == db.choice_value("CalCommand", "Method", "HARMONIC_CONSTANT_SPEED")
    assert figures["QUALITY"] == 2, figures  # REFUSED
    assert figures["REFUSAL_REASON"] == 17, figures  # the shaft stopped during the run
    assert abs(figures["MIN_SPEED_DPS"]) < 0.2 * 720.0 and figures["MEAN_SPEED_DPS"] > 300.0, figures
    # Nothing changed: still uncalibrated (AngleData says so), and the log names the reason.
    assert c.read_parameter(0) == 0, "CAL_VALID after a refused fit"
    after = rx.mark()
    time.sleep(0.5)
    frames = g.decode_angle_frames(rx.messages(lambda m: m.arbitration_id == db.id("AngleData"),
                                               after))
    log_text = run.gw.log()
    run.stop()
    assert len(frames) >= 30 and {x.status for x in frames} == {"NOT_CALIBRATED"}, (
        Counter(x.status for x in frames))
    assert "calibration fit refused (NACK_FIT_FAILED): the shaft stopped" in log_text, log_text


def test_candump_log_of_the_calibrations_decodes_the_same(bus, log):
    rx, dump = bus
    time.sleep(0.2)
    dump.stop(timeout=5)
    summary = g.compare_candump_decoders(dump.stdout_path)
    g.report(log, f"candump -L log of the calibrations: {summary}")
    # Every message of the DBC, the unasked frames among them.
    assert all(summary["by_name"].get(n, 0) > 0
               for n in ("AngleData", "Diagnostics", "CalCommand", "CalResponse")), summary
