// Generating a sample does not allocate: the global operator new is replaced by a counting
// one, and a long run of next() must leave the count unchanged.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "calib/sim/scenarios.hpp"
#include "calib/sim/simulator.hpp"

// The replacement pair below is malloc/free based; GCC's -Wmismatched-new-delete cannot see
// that they belong together once inlined (seen under the sanitizer build).
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

namespace {
std::atomic<std::size_t> g_allocations{0};
}

void* operator new(std::size_t size) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  std::free(p);
}

namespace agw::calib::sim {
namespace {

TEST(NoAllocation, NextDoesNotAllocateInAnyNamedScenario) {
  for (const auto name : scenario_names()) {
    auto sim = Simulator::create(*named_scenario(name));
    ASSERT_TRUE(sim) << name;
    calib::Sample s;
    Truth t;
    const std::size_t before = g_allocations.load();
    // Sleep windows, faults and the end of the plan included (up to 6 s at 20 kHz).
    const std::size_t n = sim->sample_count() + 1000;
    for (std::size_t i = 0; i < n; ++i)
      sim->next(s, t);
    sim->reset();
    for (int i = 0; i < 100; ++i)
      sim->next(s, t);
    EXPECT_EQ(g_allocations.load(), before) << name;
  }
}

TEST(NoAllocation, TheCounterReallyCounts) {
  // The test above cannot pass by accident: an allocation is seen.
  const std::size_t before = g_allocations.load();
  static int* volatile sink = nullptr;
  sink = new int(3);
  EXPECT_EQ(g_allocations.load(), before + 1);
  delete sink;
}

}  // namespace
}  // namespace agw::calib::sim
