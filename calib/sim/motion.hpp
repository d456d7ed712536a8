// calib/sim/motion.hpp — the shaft trajectory of a MotionPlan as a pure function of time:
// position (continuous, multi-turn, degrees) and velocity (deg/s) at any t ≥ 0, so that the
// simulator can also evaluate it between samples (Hall sub-steps, counter sampling in sleep).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "calib/sim/scenario.hpp"

namespace agw::calib::sim {

struct ShaftState {
  double position_deg = 0.0;
  double velocity_dps = 0.0;
};

class MotionProfile {
 public:
  /// `plan` must be valid (validate()); `seed` drives RandomMotion segments.
  MotionProfile(const MotionPlan& plan, std::uint64_t seed);

  /// State at time t (t < 0 is treated as 0). No allocation, thread-safe.
  [[nodiscard]] ShaftState at(double t_s) const noexcept;

  /// Length of one pass of the plan.
  [[nodiscard]] double duration_s() const noexcept { return duration_s_; }

 private:
  static constexpr std::size_t kRandomComponents = 8;
  struct RandomComponents {
    std::array<double, kRandomComponents> amplitude_deg{};
    std::array<double, kRandomComponents> omega_rad_s{};
    std::array<double, kRandomComponents> phase_rad{};
  };
  struct Piece {
    MotionSegment segment;
    double start_s = 0.0;
    double duration_s = 0.0;
    double start_deg = 0.0;
    RandomComponents random{};
  };

  [[nodiscard]] ShaftState within_pass(double t_s) const noexcept;
  [[nodiscard]] static ShaftState evaluate(const Piece& piece, double u_s) noexcept;

  std::vector<Piece> pieces_;
  double start_deg_ = 0.0;
  double end_deg_ = 0.0;  ///< position at the end of one pass
  double duration_s_ = 0.0;
  bool repeat_ = false;
};

}  // namespace agw::calib::sim
