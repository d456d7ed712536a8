// gateway/commands/triple_buffer.hpp — hands the latest value from one writer thread to one
// reader thread without locks or allocation: three preallocated slots, one atomic exchange per
// publish or refresh. The reader always sees a complete value, the latest one published, and
// never blocks the writer (nor the writer the reader). Used to switch a new calibration into
// the sampling thread between two samples, and to hand the latest observation back.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>

namespace agw::gateway::commands {

template <class T>
class TripleBuffer {
 public:
  TripleBuffer() = default;
  explicit TripleBuffer(const T& initial) { slots_.fill(initial); }
  TripleBuffer(const TripleBuffer&) = delete;
  TripleBuffer& operator=(const TripleBuffer&) = delete;

  // ---- writer thread
  /// The slot to fill before publish(); its content is stale (an older value).
  [[nodiscard]] T& back() noexcept { return slots_[back_]; }
  /// Makes back() the latest value.
  void publish() noexcept {
    back_ = static_cast<std::uint8_t>(middle_.exchange(back_ | kFresh, std::memory_order_acq_rel) &
                                      kIndexMask);
  }

  // ---- reader thread
  /// Takes the latest published value into front(); false when nothing new was published.
  bool refresh() noexcept {
    if ((middle_.load(std::memory_order_acquire) & kFresh) == 0) return false;
    front_ =
        static_cast<std::uint8_t>(middle_.exchange(front_, std::memory_order_acq_rel) & kIndexMask);
    return true;
  }
  [[nodiscard]] const T& front() const noexcept { return slots_[front_]; }

 private:
  static constexpr std::uint8_t kIndexMask = 0x3;
  static constexpr std::uint8_t kFresh = 0x4;
  std::array<T, 3> slots_{};
  std::uint8_t front_ = 0;  // reader-owned
  std::uint8_t back_ = 2;   // writer-owned
  std::atomic<std::uint8_t> middle_{1};
};

}  // namespace agw::gateway::commands
