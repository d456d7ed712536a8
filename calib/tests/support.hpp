// Test helpers for agw_calib: simulator runs with truth, and a tiny exact (noise-free) sample
// generator for math tests that must not depend on the simulator's details.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <string_view>
#include <vector>

#include "calib/angle_wrap.hpp"
#include "calib/sim/scenarios.hpp"
#include "calib/sim/simulator.hpp"
#include "calib/types.hpp"

namespace agw::calib::test {

inline constexpr double kDegToRad = 0.017453292519943295;

struct Run {
  std::vector<Sample> samples;
  std::vector<sim::Truth> truth;
};

inline sim::Scenario named(std::string_view name) {
  auto sc = sim::named_scenario(name);
  EXPECT_TRUE(sc.has_value()) << "simulator has no scenario " << name;
  return sc.value_or(sim::Scenario{});
}

inline Run run(const sim::Scenario& sc) {
  Run r;
  auto s = sim::simulate(sc, &r.truth);
  EXPECT_TRUE(s.has_value()) << (s ? "" : s.error().field + ": " + s.error().message);
  if (s) r.samples = std::move(*s);
  return r;
}

inline Run run(std::string_view name) {
  return run(named(name));
}

inline std::vector<double> shaft_of(const Run& r) {
  std::vector<double> v(r.truth.size());
  for (std::size_t i = 0; i < v.size(); ++i)
    v[i] = r.truth[i].shaft_deg;
  return v;
}

/// An exact sample of the ElectricalParams model at field angle θ (Hall bits ideal, no counter).
inline Sample exact_sample(double theta_deg, const ElectricalParams& p, double t_s = 0.0,
                           double vcc = 3.3) {
  const double phi = 2.0 * theta_deg * kDegToRad;
  const double sd = p.offset_sin + p.amplitude_sin * std::sin(phi + p.beta_rad);
  const double cd = p.offset_cos + p.amplitude_cos * std::cos(phi);
  Sample s;
  s.t_s = t_s;
  s.sin_p = 0.5 * vcc + 0.5 * sd;
  s.sin_n = 0.5 * vcc - 0.5 * sd;
  s.cos_p = 0.5 * vcc + 0.5 * cd;
  s.cos_n = 0.5 * vcc - 0.5 * cd;
  s.q0 = std::sin(theta_deg * kDegToRad) < 0.0;
  s.q1 = std::cos(theta_deg * kDegToRad) < 0.0;
  return s;
}

/// Exact samples over θ in [from, to] (n points, evenly spaced, t = i·dt).
inline std::vector<Sample> exact_arc(double from_deg, double to_deg, std::size_t n,
                                     const ElectricalParams& p, double dt = 1e-4) {
  std::vector<Sample> v;
  v.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double th = from_deg + (to_deg - from_deg) * static_cast<double>(i) /
                                     static_cast<double>(n > 1 ? n - 1 : 1);
    v.push_back(exact_sample(th, p, static_cast<double>(i) * dt));
  }
  return v;
}

using calib::wrap180;
using calib::wrap360;

}  // namespace agw::calib::test
