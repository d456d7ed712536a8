// calib/sim/src/motion.cpp — evaluation of the motion segments (closed forms, no integration, so
// any time can be evaluated directly and exactly).
#include "calib/sim/motion.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "calib/sim/random.hpp"

namespace agw::calib::sim {
namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;
constexpr double kDegToRad = std::numbers::pi / 180.0;

}  // namespace

MotionProfile::MotionProfile(const MotionPlan& plan, std::uint64_t seed)
    : start_deg_(plan.start_deg), repeat_(plan.repeat) {
  double t = 0.0;
  double position = plan.start_deg;
  pieces_.reserve(plan.segments.size());
  for (std::size_t i = 0; i < plan.segments.size(); ++i) {
    Piece piece{plan.segments[i], t, segment_duration_s(plan.segments[i]), position, {}};
    if (const auto* r = std::get_if<RandomMotion>(&piece.segment)) {
      // An independent stream per segment, so that editing one segment leaves the others.
      RandomStream rng(seed ^ (0xA0761D6478BD642Full * (i + 1)));
      double weighted = 0.0;
      for (std::size_t k = 0; k < kRandomComponents; ++k) {
        const double f_hz = r->bandwidth_hz * (0.1 + 0.9 * rng.uniform());
        piece.random.omega_rad_s[k] = kTwoPi * f_hz;
        piece.random.phase_rad[k] = kTwoPi * rng.uniform();
        piece.random.amplitude_deg[k] = 0.2 + 0.8 * rng.uniform();  // weight for now
        weighted += piece.random.amplitude_deg[k] * piece.random.omega_rad_s[k];
      }
      // Σ a_k ω_k = max speed: |velocity| can never exceed it.
      for (auto& a : piece.random.amplitude_deg)
        a *= r->max_speed_dps / weighted;
    } else if (const auto* h = std::get_if<HandTurned>(&piece.segment)) {
      // Relative speed components: Σ |a_k| = variation, so the speed stays within ±variation.
      RandomStream rng(seed ^ (0xE7037ED1A0B428DBull * (i + 1)));
      double total = 0.0;
      for (std::size_t k = 0; k < kRandomComponents; ++k) {
        piece.random.omega_rad_s[k] = kTwoPi / (h->period_s * (1.0 + 2.0 * rng.uniform()));
        piece.random.phase_rad[k] = kTwoPi * rng.uniform();
        piece.random.amplitude_deg[k] = 0.2 + 0.8 * rng.uniform();  // weight for now
        total += piece.random.amplitude_deg[k];
      }
      for (auto& a : piece.random.amplitude_deg)
        a *= h->variation / total;  // a fraction of the mean speed
    }
    position = evaluate(piece, piece.duration_s).position_deg;
    t += piece.duration_s;
    pieces_.push_back(piece);
  }
  end_deg_ = position;
  duration_s_ = t;
}

ShaftState MotionProfile::evaluate(const Piece& piece, double u) noexcept {
  struct Visitor {
    const Piece& p;
    double u;
    ShaftState operator()(const ConstantSpeed& m) const {
      return {p.start_deg + m.speed_dps * u, m.speed_dps};
    }
    ShaftState operator()(const Sweep& m) const {
      if (m.shape == SweepShape::kSine) {
        const double w = kTwoPi / m.period_s;
        return {p.start_deg + m.amplitude_deg * std::sin(w * u),
                m.amplitude_deg * w * std::cos(w * u)};
      }
      const double x = u / m.period_s - std::floor(u / m.period_s);  // phase in [0, 1)
      const double speed = 4.0 * m.amplitude_deg / m.period_s;
      if (x < 0.25) return {p.start_deg + speed * m.period_s * x, speed};
      if (x < 0.75) return {p.start_deg + speed * m.period_s * (0.5 - x), -speed};
      return {p.start_deg + speed * m.period_s * (x - 1.0), speed};
    }
    ShaftState operator()(const RandomMotion&) const {
      ShaftState s{p.start_deg, 0.0};
      for (std::size_t k = 0; k < kRandomComponents; ++k) {
        const double a = p.random.amplitude_deg[k], w = p.random.omega_rad_s[k],
                     ph = p.random.phase_rad[k];
        s.position_deg += a * (std::sin(w * u + ph) - std::sin(ph));
        s.velocity_dps += a * w * std::cos(w * u + ph);
      }
      return s;
    }
    ShaftState operator()(const Stairs& m) const {
      const double cycle = m.hold_s + m.move_s;
      auto k = static_cast<std::uint32_t>(std::floor(u / cycle));
      if (k >= m.steps) return {p.start_deg + m.steps * m.step_deg, 0.0};
      const double r = u - k * cycle;
      const double base = p.start_deg + k * m.step_deg;
      if (r < m.move_s) {
        const double x = r / m.move_s;
        return {base + m.step_deg * 0.5 * (1.0 - std::cos(std::numbers::pi * x)),
                m.step_deg * 0.5 * std::numbers::pi / m.move_s * std::sin(std::numbers::pi * x)};
      }
      return {base + m.step_deg, 0.0};
    }
    ShaftState operator()(const Hold&) const { return {p.start_deg, 0.0}; }
    ShaftState operator()(const Drive& m) const {
      const double v0 = m.start_speed_dps;
      const double a = (m.end_speed_dps - v0) / m.duration_s;
      const double base = v0 * u + 0.5 * a * u * u;  // ∫ v
      const double v = v0 + a * u;
      ShaftState s{p.start_deg + base, v};
      for (const SpeedRipple& r : m.ripple) {
        const double ph0 = r.phase_deg * kDegToRad;
        if (r.frequency_hz > 0.0) {
          // δ ∫ (v0 + a s) cos(w s + ψ) ds, by parts.
          const double w = kTwoPi * r.frequency_hz;
          auto prim = [&](double x) {
            return (v0 + a * x) * std::sin(w * x + ph0) / w + a * std::cos(w * x + ph0) / (w * w);
          };
          s.position_deg += r.fraction * (prim(u) - prim(0.0));
          s.velocity_dps += v * r.fraction * std::cos(w * u + ph0);
        } else {
          // Phase q·(base angle): d/du sin(q·base + ψ) = q·v·cos(…) (radians), so the ripple's
          // integral is δ/q·sin(…) — periodic in the shaft angle.
          const double q = r.order * kDegToRad;
          s.position_deg += r.fraction / q * (std::sin(q * base + ph0) - std::sin(ph0));
          s.velocity_dps += v * r.fraction * std::cos(q * base + ph0);
        }
      }
      return s;
    }
    ShaftState operator()(const HandTurned& m) const {
      ShaftState s{p.start_deg + m.mean_speed_dps * u, m.mean_speed_dps};
      for (std::size_t k = 0; k < kRandomComponents; ++k) {
        const double a = p.random.amplitude_deg[k], w = p.random.omega_rad_s[k],
                     ph = p.random.phase_rad[k];
        s.position_deg -= m.mean_speed_dps * a * (std::cos(w * u + ph) - std::cos(ph)) / w;
        s.velocity_dps += m.mean_speed_dps * a * std::sin(w * u + ph);
      }
      return s;
    }
  };
  return std::visit(Visitor{piece, u}, piece.segment);
}

ShaftState MotionProfile::within_pass(double t) const noexcept {
  // Few pieces: binary search on the start times.
  const auto it = std::upper_bound(pieces_.begin(), pieces_.end(), t,
                                   [](double v, const Piece& p) { return v < p.start_s; });
  const Piece& piece = it == pieces_.begin() ? pieces_.front() : *(it - 1);
  return evaluate(piece, std::clamp(t - piece.start_s, 0.0, piece.duration_s));
}

ShaftState MotionProfile::at(double t) const noexcept {
  if (pieces_.empty()) return {start_deg_, 0.0};
  if (!(t > 0.0)) t = 0.0;
  if (t < duration_s_) return within_pass(t);
  if (!repeat_) return {end_deg_, 0.0};
  const double pass = std::floor(t / duration_s_);
  const double u = t - pass * duration_s_;
  ShaftState s = within_pass(u);
  s.position_deg += pass * (end_deg_ - start_deg_);
  return s;
}

}  // namespace agw::calib::sim
