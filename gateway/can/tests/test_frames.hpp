// Test support for the gateway/can tests: a classic CAN data frame from its bytes.
#pragma once

#include <algorithm>
#include <cstdint>
#include <initializer_list>

#include "protocol/can_frame.hpp"

namespace agw::gateway::can::test {

inline protocol::CanFrame data_frame(std::uint32_t id, std::initializer_list<std::uint8_t> bytes,
                                     bool extended = false) {
  protocol::CanFrame f;
  f.id = id;
  f.extended = extended;
  f.len = static_cast<std::uint8_t>(bytes.size());
  std::copy(bytes.begin(), bytes.end(), f.data.begin());
  return f;
}

}  // namespace agw::gateway::can::test
