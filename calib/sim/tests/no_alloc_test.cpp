// Generating a sample does not allocate: the global operator new is replaced by a counting
// one (agw_test_counting_new), and a long run of next() must leave the count unchanged.
#include <gtest/gtest.h>

#include <cstdint>

#include "calib/sim/scenarios.hpp"
#include "calib/sim/simulator.hpp"
#include "calib/tests/counting_new.hpp"

namespace agw::calib::sim {
namespace {

TEST(NoAllocation, NextDoesNotAllocateInAnyNamedScenario) {
  for (const auto name : scenario_names()) {
    auto sim = Simulator::create(*named_scenario(name));
    ASSERT_TRUE(sim) << name;
    calib::Sample s;
    Truth t;
    const std::uint64_t before = agw::test::new_calls();
    // Sleep windows, faults and the end of the plan included (up to 6 s at 20 kHz).
    const std::size_t n = sim->sample_count() + 1000;
    for (std::size_t i = 0; i < n; ++i)
      sim->next(s, t);
    sim->reset();
    for (int i = 0; i < 100; ++i)
      sim->next(s, t);
    EXPECT_EQ(agw::test::new_calls(), before) << name;
  }
}

TEST(NoAllocation, TheCounterReallyCounts) {
  // The test above cannot pass by accident: an allocation is seen.
  const std::uint64_t before = agw::test::new_calls();
  static int* volatile sink = nullptr;
  sink = new int(3);
  EXPECT_EQ(agw::test::new_calls(), before + 1);
  delete sink;
}

}  // namespace
}  // namespace agw::calib::sim
