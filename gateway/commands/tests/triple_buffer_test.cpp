// TripleBuffer: single-threaded semantics and a two-thread run where the reader must always see
// a complete value (both halves equal) and never an older one than before.
#include "gateway/commands/triple_buffer.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <thread>

namespace agw::gateway::commands {
namespace {

struct Pair {
  std::uint64_t a = 0;
  std::array<std::uint64_t, 64> padding{};  // a value too large to copy atomically
  std::uint64_t b = 0;
};

TEST(TripleBuffer, LatestValueOnce) {
  TripleBuffer<int> buffer(5);
  EXPECT_FALSE(buffer.refresh());
  EXPECT_EQ(buffer.front(), 5);
  buffer.back() = 1;
  buffer.publish();
  buffer.back() = 2;
  buffer.publish();
  EXPECT_TRUE(buffer.refresh());
  EXPECT_EQ(buffer.front(), 2) << "the latest, not the first";
  EXPECT_FALSE(buffer.refresh());
  EXPECT_EQ(buffer.front(), 2);
  buffer.back() = 3;
  buffer.publish();
  EXPECT_TRUE(buffer.refresh());
  EXPECT_EQ(buffer.front(), 3);
}

TEST(TripleBuffer, ReaderSeesCompleteIncreasingValues) {
  TripleBuffer<Pair> buffer;
  constexpr std::uint64_t kCount = 200000;
  std::atomic<bool> done{false};
  std::thread writer([&] {
    for (std::uint64_t i = 1; i <= kCount; ++i) {
      Pair& p = buffer.back();
      p.a = i;
      p.padding.fill(i);
      p.b = i;
      buffer.publish();
    }
    done = true;
  });
  std::uint64_t last = 0, reads = 0;
  bool torn = false, backwards = false;
  for (;;) {
    const bool writer_done = done.load();
    if (!buffer.refresh()) {
      if (writer_done) break;
      continue;
    }
    const Pair& p = buffer.front();
    torn |= p.a != p.b || p.padding[31] != p.a;
    backwards |= p.a < last;
    last = p.a;
    ++reads;
  }
  writer.join();
  EXPECT_FALSE(torn);
  EXPECT_FALSE(backwards);
  EXPECT_GT(reads, 0u);
  EXPECT_EQ(buffer.front().a, kCount) << "the last value published arrives";
}

}  // namespace
}  // namespace agw::gateway::commands
