// calib/sim/src/simulator.cpp — the forward model, one sample at a time (see simulator.hpp).
#include "calib/sim/simulator.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <utility>

namespace agw::calib::sim {
namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;
constexpr double kRadToDeg = 180.0 / std::numbers::pi;

/// The largest field-angle step between two Hall evaluations while awake. The real latches
/// are continuous; 30° is well below a quadrant and below any hysteresis the model accepts.
constexpr double kMaxHallStepDeg = 30.0;
constexpr int kMaxHallSubsteps = 4096;  ///< bound on the work per sample

/// Gray code Q1Q0 → quadrant index: 00 → 0, 10 → 1, 11 → 2, 01 → 3.
constexpr int quadrant_of(bool q0, bool q1) noexcept {
  return q1 ? (q0 ? 2 : 1) : (q0 ? 3 : 0);
}

/// Smallest n with n / rate ≥ t (the same double expression as the sample times).
std::uint64_t first_index_at_or_after(double t, double rate) noexcept {
  if (!(t > 0.0)) return 0;
  auto n = static_cast<std::uint64_t>(std::ceil(t * rate));
  while (n > 0 && static_cast<double>(n - 1) / rate >= t)
    --n;
  while (static_cast<double>(n) / rate < t)
    ++n;
  return n;
}

/// Sleep-mode sampling ladders of the TMAG6181 (sensor-facts.md): after a quadrant change the
/// counter samples at the first interval and backs off one rung per quiet sample.
constexpr double kActiveTurnsLadder[] = {0.2e-3, 0.4e-3, 0.8e-3, 1.6e-3};
constexpr double kLowPowerLadder[] = {1.6e-3, 3.2e-3, 6.4e-3, 12.8e-3, 25.6e-3};

std::span<const double> ladder_of(const SleepWindow& w) noexcept {
  switch (w.mode) {
    case SleepMode::kActiveTurns:
      return kActiveTurnsLadder;
    case SleepMode::kLowPower:
      return kLowPowerLadder;
    case SleepMode::kFixedInterval:
      break;
  }
  return {&w.interval_s, 1};
}

}  // namespace

// ---------------------------------------------------------------------------------------------

double field_angle_deg(const MagnetParams& m, double shaft_deg) noexcept {
  const double wobble_deg =
      m.eccentricity_deg * std::sin((shaft_deg + m.eccentricity_phase_deg) * kDegToRad);
  const double phi_deg = shaft_deg + wobble_deg;
  const double phi = phi_deg * kDegToRad;
  const double theta_wrapped =
      std::atan2(m.field_y_mT * std::sin(phi), m.field_x_mT * std::cos(phi));
  // Lift onto the continuous angle next to φ' (the ellipse moves the angle by far less than
  // 180°, so the nearest branch is the right one).
  const double diff = std::remainder(theta_wrapped * kRadToDeg - phi_deg, 360.0);
  return phi_deg + diff + m.mount_offset_deg;
}

calib::ElectricalParams electrical_truth(const BridgeParams& b) noexcept {
  const double a = b.agc_ratio * b.vcc_v;
  const double k = b.amplitude_mismatch;
  calib::ElectricalParams e;
  e.offset_sin = b.offset_sin_v;
  e.offset_cos = b.offset_cos_v;
  e.amplitude_sin = 2.0 * a / (2.0 - k);
  e.amplitude_cos = e.amplitude_sin * (1.0 - k);
  e.beta_rad = b.beta_deg * kDegToRad;
  return e;
}

MechanicalErrorTruth mechanical_error_truth(const SensorParams& sensor,
                                            std::span<const std::uint8_t> orders) {
  // A perfect electrical calibration removes offsets, amplitudes and β exactly (the app note's
  // eq 10 inverse); what is left is the magnet's error plus the bridge 3rd harmonic.
  constexpr int kPoints = 8192;
  const double beta = sensor.bridge.beta_deg * kDegToRad;
  const double h3 = sensor.bridge.harmonic3;
  std::vector<double> theta_m(kPoints), error(kPoints);
  for (int j = 0; j < kPoints; ++j) {
    const double shaft = 360.0 * j / kPoints;
    const double theta = field_angle_deg(sensor.magnet, shaft);
    const double psi = 2.0 * theta * kDegToRad;
    const double s = std::sin(psi + beta) - h3 * std::sin(3.0 * (psi + beta));
    const double c = std::cos(psi) + h3 * std::cos(3.0 * psi);
    const double e_deg = std::atan2((s - c * std::sin(beta)) / std::cos(beta), c) * kRadToDeg / 2.0;
    const double measured = e_deg + 180.0 * std::round((theta - e_deg) / 180.0);
    theta_m[j] = measured;
    error[j] = measured - shaft;
  }
  // Fourier projection over the measured angle (trapezoids on the non-uniform grid).
  auto integrate = [&](auto weight) {
    double sum = 0.0;
    for (int j = 0; j < kPoints; ++j) {
      const int k = (j + 1) % kPoints;
      const double t1 = theta_m[k] + (k == 0 ? 360.0 : 0.0);
      const double w0 = error[j] * weight(theta_m[j]), w1 = error[k] * weight(t1);
      sum += 0.5 * (w0 + w1) * (t1 - theta_m[j]);
    }
    return sum;
  };
  MechanicalErrorTruth out;
  out.constant_deg = integrate([](double) { return 1.0; }) / 360.0;
  auto& h = out.harmonics;
  for (const std::uint8_t order : orders) {
    if (h.count >= calib::kMaxHarmonics) break;
    const double n = order;
    h.order[h.count] = order;
    h.cos_coef[h.count] = integrate([n](double t) { return std::cos(n * t * kDegToRad); }) / 180.0;
    h.sin_coef[h.count] = integrate([n](double t) { return std::sin(n * t * kDegToRad); }) / 180.0;
    ++h.count;
  }
  for (int j = 0; j < kPoints; ++j) {
    double model = out.constant_deg;
    for (std::size_t i = 0; i < h.count; ++i) {
      const double a = h.order[i] * theta_m[j] * kDegToRad;
      model += h.cos_coef[i] * std::cos(a) + h.sin_coef[i] * std::sin(a);
    }
    out.residual_peak_deg = std::max(out.residual_peak_deg, std::abs(error[j] - model));
  }
  return out;
}

// ---------------------------------------------------------------------------------------------

std::expected<Simulator, ScenarioError> Simulator::create(Scenario scenario) {
  if (auto ok = validate(scenario); !ok) return std::unexpected(std::move(ok.error()));
  return Simulator(std::move(scenario));
}

Simulator::Simulator(Scenario scenario)
    : scenario_(std::move(scenario)),
      motion_(scenario_.motion, scenario_.seed),
      noise_(scenario_.seed) {
  const auto e = electrical_truth(scenario_.sensor.bridge);
  amp_sin_ = e.amplitude_sin;
  amp_cos_ = e.amplitude_cos;
  beta_rad_ = e.beta_rad;
  sin_hyst_ = std::sin(0.5 * scenario_.sensor.hall.hysteresis_deg * kDegToRad);

  const double rate = scenario_.sample_rate_hz;
  const double duration = motion_.duration_s();
  std::uint64_t count = first_index_at_or_after(duration, rate);
  for (const auto& w : scenario_.sleep) {
    const double a = std::min(w.start_s, duration), b = std::min(w.end_s, duration);
    count -= first_index_at_or_after(b, rate) - first_index_at_or_after(a, rate);
  }
  sample_count_ = static_cast<std::size_t>(count);
  reset();
}

void Simulator::reset() noexcept {
  noise_ = RandomStream(scenario_.seed);
  n_ = 0;
  emitted_ = 0;
  next_sleep_ = 0;
  have_last_ = false;
  ambiguous_ = 0;
  counter_ = scenario_.sensor.counter.initial;

  // Power-up at t = 0: the latches take the state of the field, without hysteresis.
  faults_at(0.0);
  const double field = field_at(motion_.at(0.0).position_deg);
  const double mis = scenario_.sensor.hall.misalignment_deg;
  latch_.q0 = std::sin((field + mis) * kDegToRad) < 0.0;
  latch_.q1 = std::cos((field + mis) * kDegToRad) < 0.0;
  out_ = latch_;
  counter_valid_ = false;
  hall_step(field, 0.0);  // applies latch faults, sets quadrant_
}

bool Simulator::finished() const noexcept {
  return emitted_ >= sample_count_;
}

double Simulator::field_at(double shaft_deg) const noexcept {
  return field_angle_deg(scenario_.sensor.magnet, shaft_deg);
}

void Simulator::faults_at(double t) noexcept {
  active_ = ActiveFaults{};
  for (const auto& f : scenario_.faults) {
    if (t < f.start_s || t >= f.end_s) continue;
    active_.mask |= 1u << f.action.index();
    if (const auto* r = std::get_if<RadiusCollapse>(&f.action)) {
      active_.amplitude_scale *= r->scale;
    } else if (const auto* o = std::get_if<OffsetFault>(&f.action)) {
      active_.offset_sin_v += o->sin_v + o->sin_v_per_s * (t - f.start_s);
      active_.offset_cos_v += o->cos_v + o->cos_v_per_s * (t - f.start_s);
    } else if (const auto* h = std::get_if<HallFault>(&f.action)) {
      active_.hall = *h;
    } else if (const auto* s = std::get_if<StuckSignal>(&f.action)) {
      active_.stuck = *s;
    } else if (const auto* d = std::get_if<DiagnosticBandFault>(&f.action)) {
      active_.band = *d;
    } else if (const auto* x = std::get_if<Saturation>(&f.action)) {
      active_.saturation = *x;
    }
  }
}

void Simulator::hall_step(double field_deg, double t_s) noexcept {
  const HallFault* fault = active_.hall ? &*active_.hall : nullptr;
  const double mis = scenario_.sensor.hall.misalignment_deg;
  double shift0 = 0.0, shift1 = 0.0;
  if (fault != nullptr && fault->mode == HallFaultMode::kShifted) {
    if (fault->latch != HallLatch::kQ1) shift0 = fault->shift_deg;
    if (fault->latch != HallLatch::kQ0) shift1 = fault->shift_deg;
  }
  const double a0 = (field_deg + mis + shift0) * kDegToRad;
  const double s = std::sin(a0);
  const double c =
      shift1 == shift0 ? std::cos(a0) : std::cos((field_deg + mis + shift1) * kDegToRad);
  // Each latch switches only once the angle is hysteresis/2 past its edge.
  if (s < -sin_hyst_) latch_.q0 = true;
  if (s > sin_hyst_) latch_.q0 = false;
  if (c < -sin_hyst_) latch_.q1 = true;
  if (c > sin_hyst_) latch_.q1 = false;

  out_ = latch_;
  if (fault != nullptr && fault->mode != HallFaultMode::kShifted) {
    auto apply = [&](bool& q) {
      q = fault->mode == HallFaultMode::kStuck ? fault->stuck_value : !q;
    };
    if (fault->latch != HallLatch::kQ1) apply(out_.q0);
    if (fault->latch != HallLatch::kQ0) apply(out_.q1);
  }

  const int quadrant = quadrant_of(out_.q0, out_.q1);
  if (counter_valid_) {
    switch ((quadrant - quadrant_) & 3) {
      case 1:
        counter_ = counter_ == 1023 ? -1024 : counter_ + 1;
        break;
      case 3:
        counter_ = counter_ == -1024 ? 1023 : counter_ - 1;
        break;
      case 2:
        ++ambiguous_;  // two quadrants between two looks: direction unknown, not counted
        break;
      default:
        break;
    }
  }
  counter_valid_ = true;
  quadrant_ = quadrant;
  last_hall_t_ = t_s;
  last_hall_field_ = field_deg;
}

void Simulator::run_sleep(const SleepWindow& w) noexcept {
  const auto ladder = ladder_of(w);
  std::size_t rung = ladder.size() - 1;  // start at the base interval
  double t = std::max(w.start_s, last_hall_t_);
  while (t < w.end_s) {
    faults_at(t);
    const int before = quadrant_;
    hall_step(field_at(motion_.at(t).position_deg), t);
    rung = quadrant_ != before ? 0 : std::min(rung + 1, ladder.size() - 1);
    t += ladder[rung];
  }
  // Wake-up: the latches are powered again and seen at the end of the window.
  faults_at(w.end_s);
  hall_step(field_at(motion_.at(w.end_s).position_deg), w.end_s);
}

void Simulator::next(calib::Sample& out, Truth& truth) noexcept {
  const double rate = scenario_.sample_rate_hz;
  double t = static_cast<double>(n_) / rate;
  while (next_sleep_ < scenario_.sleep.size() && t >= scenario_.sleep[next_sleep_].start_s) {
    const auto& w = scenario_.sleep[next_sleep_];
    if (t < w.end_s) {
      run_sleep(w);
      n_ = first_index_at_or_after(w.end_s, rate);
      t = static_cast<double>(n_) / rate;
    }
    ++next_sleep_;
  }

  faults_at(t);
  const ShaftState shaft = motion_.at(t);
  const double field = field_at(shaft.position_deg);

  // Hall latches and counter, sub-stepped when the field moved far since the last look.
  const double dt = t - last_hall_t_;
  const double travel =
      std::max(std::abs(field - last_hall_field_), std::abs(shaft.velocity_dps) * dt);
  const int steps =
      std::min(kMaxHallSubsteps, static_cast<int>(std::ceil(travel / kMaxHallStepDeg)));
  const double t0 = last_hall_t_;
  for (int k = 1; k < steps; ++k) {
    const double tk = t0 + dt * k / steps;
    hall_step(field_at(motion_.at(tk).position_deg), tk);
  }
  hall_step(field, t);

  // AMR bridges behind the AGC (differential), then the single-ended outputs.
  const auto& b = scenario_.sensor.bridge;
  const double psi = 2.0 * field * kDegToRad;
  const double sa = std::sin(psi + beta_rad_);
  const double cp = std::cos(psi);
  const double s3 = sa * (3.0 - 4.0 * sa * sa);  // sin 3x
  const double c3 = cp * (4.0 * cp * cp - 3.0);  // cos 3x
  const double scale = active_.amplitude_scale;
  const double sin_diff = b.offset_sin_v + b.offset_drift_sin_v_per_s * t + active_.offset_sin_v +
                          amp_sin_ * scale * (sa - b.harmonic3 * s3);
  const double cos_diff = b.offset_cos_v + b.offset_drift_cos_v_per_s * t + active_.offset_cos_v +
                          amp_cos_ * scale * (cp + b.harmonic3 * c3);
  const double mid = 0.5 * b.vcc_v;
  double v[4] = {mid + 0.5 * sin_diff, mid - 0.5 * sin_diff, mid + 0.5 * cos_diff,
                 mid - 0.5 * cos_diff};
  if (active_.band) {
    const double level =
        (active_.band->band == Band::kLow ? kDiagnosticLevelLow : kDiagnosticLevelHigh) * b.vcc_v;
    for (double& x : v)
      x = level;
  }
  for (double& x : v)
    x += b.noise_rms_v * noise_.normal();  // always 4 draws: same noise stream
  if (active_.saturation)
    v[static_cast<int>(active_.saturation->output)] =
        active_.saturation->rail == Rail::kHigh ? b.vcc_v : 0.0;
  for (double& x : v)
    x = std::clamp(x, 0.0, b.vcc_v);
  if (b.adc_bits > 0) {
    const double codes = std::ldexp(1.0, static_cast<int>(b.adc_bits));
    const double lsb = b.adc_ref_v / codes;
    for (double& x : v)
      x = std::clamp(std::round(x / lsb), 0.0, codes - 1.0) * lsb;
  }

  out.t_s = t;
  out.sin_p = v[0];
  out.sin_n = v[1];
  out.cos_p = v[2];
  out.cos_n = v[3];
  out.q0 = out_.q0;
  out.q1 = out_.q1;
  out.has_quadrant_count = scenario_.sensor.counter.enabled;
  out.quadrant_count = scenario_.sensor.counter.enabled ? counter_ : 0;

  if (active_.stuck && have_last_) {
    out.sin_p = last_.sin_p;
    out.sin_n = last_.sin_n;
    out.cos_p = last_.cos_p;
    out.cos_n = last_.cos_n;
    if (active_.stuck->freeze_hall) {
      out.q0 = last_.q0;
      out.q1 = last_.q1;
      out.quadrant_count = last_.quadrant_count;
    }
  }
  last_ = out;
  have_last_ = true;

  truth.t_s = t;
  truth.shaft_deg = shaft.position_deg;
  truth.shaft_velocity_dps = shaft.velocity_dps;
  truth.field_deg = field;
  truth.faults = active_.mask;
  truth.counter_ambiguous_steps = ambiguous_;
  truth.index = n_;

  ++n_;
  ++emitted_;
}

calib::Sample Simulator::next() noexcept {
  calib::Sample s;
  Truth truth;
  next(s, truth);
  return s;
}

std::expected<std::vector<calib::Sample>, ScenarioError> simulate(const Scenario& scenario,
                                                                  std::vector<Truth>* truth) {
  auto sim = Simulator::create(scenario);
  if (!sim) return std::unexpected(std::move(sim.error()));
  std::vector<calib::Sample> samples(sim->sample_count());
  if (truth != nullptr) truth->resize(samples.size());
  Truth scratch;
  for (std::size_t i = 0; i < samples.size(); ++i)
    sim->next(samples[i], truth != nullptr ? (*truth)[i] : scratch);
  return samples;
}

}  // namespace agw::calib::sim
