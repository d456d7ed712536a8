// Counts global operator new calls of the test binary that links counting_allocator.cpp
// (replaced in its own translation unit so that the compiler never sees new/free pairs).
#pragma once

#include <cstdint>

namespace agw::gateway::loop::testing {
[[nodiscard]] std::uint64_t allocation_count() noexcept;
}  // namespace agw::gateway::loop::testing
