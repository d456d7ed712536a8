// Test support for the SampleSource tests (sim, replay, hw, pipeline): start() as a gtest
// assertion that prints the SourceError.
#pragma once

#include <gtest/gtest.h>

#include <expected>

#include "gateway/source/sample_source.hpp"

namespace agw::gateway::source {

/// ASSERT_TRUE(started(source.start())): success, or a failure naming the message and the code.
inline ::testing::AssertionResult started(const std::expected<void, SourceError>& r) {
  if (r) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure()
         << r.error().message << " (" << r.error().code.message() << ")";
}

}  // namespace agw::gateway::source
