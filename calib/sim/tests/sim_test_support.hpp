// Test helpers for the simulator tests: run a scenario, collect samples and truth.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <string_view>
#include <vector>

#include "calib/sim/scenarios.hpp"
#include "calib/sim/simulator.hpp"

namespace agw::calib::sim::test {

struct Run {
  std::vector<calib::Sample> samples;
  std::vector<Truth> truth;
};

inline Run run(const Scenario& sc) {
  Run r;
  auto samples = simulate(sc, &r.truth);
  EXPECT_TRUE(samples.has_value())
      << (samples ? "" : samples.error().field + ": " + samples.error().message);
  if (samples) r.samples = std::move(*samples);
  return r;
}

inline Scenario named(std::string_view name) {
  auto sc = named_scenario(name);
  EXPECT_TRUE(sc.has_value()) << name;
  return sc.value_or(Scenario{});
}

inline double wrap360(double deg) {
  const double w = std::fmod(deg, 360.0);
  return w < 0.0 ? w + 360.0 : w;
}

}  // namespace agw::calib::sim::test
