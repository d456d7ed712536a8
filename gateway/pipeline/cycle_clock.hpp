// gateway/pipeline/cycle_clock.hpp — the timing record's clock: a free-running cycle counter read
// without a system call (x86-64: the invariant TSC; AArch64: CNTVCT_EL0), mapped onto
// CLOCK_MONOTONIC by calibration points the daemon takes once a second, off the frame path. So a
// frame's wake-up and send times cost no clock_gettime: on a user-mode Linux guest (where every
// clock read is a ptrace round trip of 50–250 µs) and on an ECU alike, recording does not
// change what is recorded.
//
// Contract:
//  - read_cycles() is a few ns, no system call, no allocation; monotonic on one machine when
//    cycle_counter_invariant() (x86-64: CPUID's invariant-TSC bit; AArch64: always).
//  - CycleCalibration::add(point) keeps the last kPoints points; usable() once two points lie
//    ≥ 0.5 s apart; to_mono_ns(cycles) = the narrowest of the last 8 points (the best anchor)
//    + slope · (cycles − its cycles), the slope over the widest baseline kept (≥ 30 s once
//    running, so NTP's slewing of CLOCK_MONOTONIC is followed within a minute). Error: about
//    half the anchor's bracket (one clock read) plus slope error × distance to the anchor.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#if defined(__x86_64__)
#include <cpuid.h>
#include <x86intrin.h>
#endif

namespace agw::gateway::pipeline {

[[nodiscard]] inline std::uint64_t read_cycles() noexcept {
#if defined(__x86_64__)
  return __rdtsc();
#elif defined(__aarch64__)
  std::uint64_t v = 0;
  asm volatile("mrs %0, cntvct_el0" : "=r"(v));
  return v;
#else
  return 0;
#endif
}

/// True when read_cycles() counts at a constant rate and never stops (usable as a clock).
[[nodiscard]] inline bool cycle_counter_invariant() noexcept {
#if defined(__x86_64__)
  unsigned a = 0, b = 0, c = 0, d = 0;
  if (__get_cpuid_max(0x80000000u, nullptr) < 0x80000007u) return false;
  __cpuid(0x80000007u, a, b, c, d);
  return (d & (1u << 8)) != 0;  // invariant TSC
#elif defined(__aarch64__)
  return true;
#else
  return false;
#endif
}

/// One calibration point: CLOCK_MONOTONIC read between two cycle reads.
struct CyclePoint {
  std::uint64_t cycles_before = 0;
  std::int64_t mono_ns = 0;
  std::uint64_t cycles_after = 0;
};

class CycleCalibration {
 public:
  static constexpr std::size_t kPoints = 64;

  void add(const CyclePoint& p) noexcept {
    points_[count_ % kPoints] = p;
    ++count_;
    update();
  }
  [[nodiscard]] bool usable() const noexcept { return usable_; }
  [[nodiscard]] std::int64_t to_mono_ns(std::uint64_t cycles) const noexcept {
    const double d = static_cast<double>(static_cast<std::int64_t>(cycles - anchor_cycles_));
    return anchor_mono_ns_ + static_cast<std::int64_t>(d * ns_per_cycle_);
  }
  [[nodiscard]] double ns_per_cycle() const noexcept { return ns_per_cycle_; }

 private:
  static std::uint64_t mid(const CyclePoint& p) noexcept {
    return p.cycles_before + (p.cycles_after - p.cycles_before) / 2;
  }
  void update() noexcept {
    const std::size_t n = count_ < kPoints ? count_ : kPoints;
    const CyclePoint& last = points_[(count_ - 1) % kPoints];
    const CyclePoint& first = points_[(count_ - n) % kPoints];  // the widest baseline kept
    if (n < 2 || last.mono_ns - first.mono_ns < 500'000'000 || mid(last) <= mid(first)) return;
    ns_per_cycle_ = static_cast<double>(last.mono_ns - first.mono_ns) /
                    static_cast<double>(mid(last) - mid(first));
    std::uint64_t best_width = UINT64_MAX;
    for (std::size_t i = 0; i < (n < 8 ? n : 8); ++i) {
      const CyclePoint& p = points_[(count_ - 1 - i) % kPoints];
      if (p.cycles_after - p.cycles_before < best_width) {
        best_width = p.cycles_after - p.cycles_before;
        anchor_cycles_ = mid(p);
        anchor_mono_ns_ = p.mono_ns;
      }
    }
    usable_ = true;
  }

  std::array<CyclePoint, kPoints> points_{};
  std::size_t count_ = 0;
  bool usable_ = false;
  double ns_per_cycle_ = 0.0;
  std::uint64_t anchor_cycles_ = 0;
  std::int64_t anchor_mono_ns_ = 0;
};

}  // namespace agw::gateway::pipeline
