// calib/io/scenario_toml.hpp — scenario files (TOML) → sim::Scenario, and back. Every key is
// documented in calib/io/DESIGN.md. A file may start from a built-in scenario
// (`base = "app-note"`) and override keys; arrays of tables (motion.segments, faults, sleep)
// replace the base's arrays as a whole. Unknown keys, wrong types, bad enum names and values
// the simulator would refuse (sim::validate) are errors with file:line:col.
#pragma once

#include <expected>
#include <filesystem>
#include <string>
#include <string_view>

#include "calib/io/error.hpp"
#include "calib/sim/scenario.hpp"

namespace agw::calib::io {

[[nodiscard]] std::expected<sim::Scenario, IoError> read_scenario_toml(
    const std::filesystem::path& path);

/// From text in memory; `source` names it in errors and gives the default scenario name.
[[nodiscard]] std::expected<sim::Scenario, IoError> parse_scenario_toml(std::string_view text,
                                                                        std::string_view source);

/// `--scenario FILE.toml|NAME`: a built-in scenario by name, else a scenario file. An argument
/// that is neither gives kUnknownScenario listing the built-in names.
[[nodiscard]] std::expected<sim::Scenario, IoError> load_scenario(std::string_view file_or_name);

/// The scenario as a complete TOML document (every key written, no `base`), which
/// parse_scenario_toml reads back to an equal Scenario.
[[nodiscard]] std::string scenario_to_toml(const sim::Scenario& scenario);

}  // namespace agw::calib::io
