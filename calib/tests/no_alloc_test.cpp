// The run-time path allocates nothing: process(), process_reference() and set_calibration()
// run with a global operator new that counts (separate binary, so nothing else is affected).
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "calib/angle_processor.hpp"
#include "calib/calibrate.hpp"
#include "calib/tests/support.hpp"

namespace {
std::atomic<long> g_allocations{0};
}

// The replacements below pair malloc/free on purpose; GCC cannot see that across inlining.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

void* operator new(std::size_t n) {
  ++g_allocations;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) {
  return operator new(n);
}
void operator delete(void* p) noexcept {
  std::free(p);
}
void operator delete[](void* p) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::size_t) noexcept {
  std::free(p);
}

namespace agw::calib {
namespace {

TEST(NoAllocation, RunTimePathAndSwap) {
  const test::Run cal_run = test::run("app-note");
  CalibrationRequest req;
  req.mechanical = MechanicalCorrection::kHarmonic;
  const Calibration harmonic = calibrate(cal_run.samples, req)->calibration;
  req.mechanical = MechanicalCorrection::kTable;
  const Calibration table = calibrate(cal_run.samples, req)->calibration;
  const test::Run r = test::run("fast-6000rpm-tmag6181");

  AngleProcessor p(harmonic);
  AngleProcessor q(table);
  const long before = g_allocations.load();
  double sink = 0.0;
  for (std::size_t i = 0; i < r.samples.size(); ++i) {
    if (i % 5000 == 0) p.set_calibration((i / 5000) % 2 ? table : harmonic);
    sink += p.process(r.samples[i]).angle_deg;
    sink += q.process_reference(r.samples[i]).angle_deg;
  }
  EXPECT_EQ(g_allocations.load() - before, 0);
  EXPECT_TRUE(std::isfinite(sink));
}

TEST(NoAllocation, CounterIsLive) {
  // The test above cannot pass vacuously: the counting operator new is in use.
  const long before = g_allocations.load();
  auto* v = new std::vector<int>(100);
  delete v;
  EXPECT_GE(g_allocations.load() - before, 2);
}

TEST(NoAllocation, EstimatorsDoNotAllocatePerSample) {
  // The fits use fixed-size storage: no allocation at all, whatever the record length.
  const test::Run r = test::run("app-note");
  const long before = g_allocations.load();
  const auto e = EllipseFit().fit(r.samples);
  const auto h = HarmonicFit().fit(r.samples, e->params, {});
  const auto t = MultipointTableBuilder().fit(r.samples, e->params, {}, 72);
  const auto m = MinMaxEstimator().fit(r.samples);
  EXPECT_EQ(g_allocations.load() - before, 0);
  EXPECT_TRUE(h.has_value() && t.has_value() && m.has_value());
}

}  // namespace
}  // namespace agw::calib
