// calib/tools/src/commands.hpp — the four commands of `angle-calib` (calib/tools/DESIGN.md), each a
// function from its options to an exit status. Messages go to stderr; outputs appear only
// when the command succeeds (atomic writes).
//
// Exit status: 0 success; 2 bad input or usage (a malformed file, a missing column, NaN, time
// not increasing, a fit refused for too little angular coverage …), with "file:line[:col]:
// message"; 1 the output could not be written.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

namespace agw::calib::tools {

inline constexpr int kExitOk = 0;
inline constexpr int kExitOutputFailed = 1;
inline constexpr int kExitBadInput = 2;

struct SimulateOptions {
  std::string scenario;  ///< built-in name or scenario file
  std::string out;
  std::optional<std::uint64_t> seed;
  bool truth = true;  ///< append shaft_deg, field_deg, shaft_velocity_dps, faults
};

struct FitOptions {
  std::string in;
  std::string out;
  std::string method = "ellipse";  ///< ellipse | minmax
  std::string harmonics;           ///< "" → 1-8 when a reference is given
  std::string reference = "none";  ///< none | constant-speed | column:NAME
  std::optional<std::size_t> table;
  /// constant-speed reference: the drive's motion model (calib/motion_model.hpp)
  std::string motion = "spline:1";  ///< spline:K (knots K ≥ 1 rev apart) | polynomial:D | line
  std::optional<std::size_t> ripple_tones;    ///< 0..3 (default 3)
  std::optional<double> max_unexplained_deg;  ///< refusal bound (default 0.004; inf = off)
};

struct ApplyOptions {
  std::string in;
  std::string params;
  std::string out;
  double vcc_v = 3.3;
};

struct ReportOptions {
  std::string in;
  std::string params;
  std::string out;
  std::string reference = "auto";  ///< auto | none | constant-speed | column:NAME
  double vcc_v = 3.3;
};

[[nodiscard]] int run_simulate(const SimulateOptions& options);
[[nodiscard]] int run_fit(const FitOptions& options);
[[nodiscard]] int run_apply(const ApplyOptions& options);
[[nodiscard]] int run_report(const ReportOptions& options);

/// `simulate --list`: the built-in scenarios with their descriptions, on stdout.
void list_scenarios();
/// `simulate --print-scenario`: the scenario as a complete TOML file, on stdout.
[[nodiscard]] int print_scenario(const std::string& scenario);

}  // namespace agw::calib::tools
