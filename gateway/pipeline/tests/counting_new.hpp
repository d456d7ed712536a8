// Counts the global operator new calls of the test binary that links counting_new.cpp (the
// replacement lives in its own translation unit so the compiler never sees a new/delete pair
// it could elide).
#pragma once

#include <cstdint>

namespace agw::gateway::test {
[[nodiscard]] std::uint64_t new_calls() noexcept;
}  // namespace agw::gateway::test
