// protocol/tests/signal_builder.hpp — a dbc::Signal built by hand (no parser), for the codec's
// tests and benchmarks.
#pragma once

#include <cstdint>
#include <string>
#include <utility>

#include "protocol/dbc/model.hpp"

namespace agw::protocol::test {

inline dbc::Signal make_signal(std::string name, std::uint32_t start, std::uint32_t length,
                               dbc::ByteOrder order = dbc::ByteOrder::kLittleEndian,
                               bool is_signed = false, double factor = 1.0, double offset = 0.0,
                               double min = 0.0, double max = 0.0) {
  dbc::Signal s;
  s.name = std::move(name);
  s.start_bit = start;
  s.length = length;
  s.byte_order = order;
  s.is_signed = is_signed;
  s.factor = factor;
  s.offset = offset;
  s.minimum = min;
  s.maximum = max;
  return s;
}

}  // namespace agw::protocol::test
