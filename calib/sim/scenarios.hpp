// calib/sim/scenarios.hpp — the built-in scenarios, by name (the list and what each is for:
// calib/sim/DESIGN.md "Named scenarios"). A scenario file can start from one (`base = NAME`).
#pragma once

#include <optional>
#include <span>
#include <string_view>

#include "calib/sim/scenario.hpp"

namespace agw::calib::sim {

/// Names of the built-in scenarios, in a stable order.
[[nodiscard]] std::span<const std::string_view> scenario_names() noexcept;

/// The built-in scenario `name` (always valid), or nullopt when there is none by that name.
[[nodiscard]] std::optional<Scenario> named_scenario(std::string_view name);

/// The app note's sensor (the one of the accuracy evaluation, calib/bench/accuracy.hpp):
/// offsets +30 / −20 mV, mismatch 3 %, β = 1.5°, noise 0.5 mV RMS per output, ellipse
/// 45/50 mT, eccentricity 0.3°, Hall 20° misaligned with 3° hysteresis.
[[nodiscard]] SensorParams app_note_sensor() noexcept;

}  // namespace agw::calib::sim
