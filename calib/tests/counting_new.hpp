// calib/tests/counting_new.hpp — counts the global operator new calls (every form: plain,
// array, aligned, nothrow) of a test binary that links the `agw_test_counting_new` object
// library (top-level CMakeLists.txt). The one allocation counter of the project's no-allocation
// tests (calib, sim, hw source, loop, CAN socket, sampling hand-over, pipeline). The
// replacement lives in its own translation unit, so the compiler never sees a new/delete pair
// it could elide. Monotonic: measure with a difference.
#pragma once

#include <cstdint>

namespace agw::test {
[[nodiscard]] std::uint64_t new_calls() noexcept;
}  // namespace agw::test
