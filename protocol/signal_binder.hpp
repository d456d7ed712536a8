// protocol/signal_binder.hpp — start-up look-ups on a MessageCodec by name: signals and the raw
// values of value-table names, keeping the first problem as a message.
//
// Contract: signal() and choice() do not stop at a problem: a missing signal gives an invalid
// handle, a missing value name nothing, and the first problem is kept in error() ("message M has
// no signal S", "M.S: value table has no \"V\""), so a caller binds a whole message and checks
// once. For start-up, not for the hot path (a problem allocates its message).
#pragma once

#include <fmt/format.h>

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>

#include "protocol/codec.hpp"

namespace agw::protocol {

class SignalBinder {
 public:
  explicit SignalBinder(const MessageCodec& codec) : codec_(codec) {}

  /// The signal's handle; an invalid one (and the error) when the message has no such signal.
  SignalHandle signal(std::string_view name) {
    const auto h = codec_.find_signal(name);
    if (!h) {
      fail(fmt::format("message {} has no signal {}", codec_.message().name, name));
      return {};
    }
    return *h;
  }
  /// The raw value of a value-table name of `h`; nothing (and the error) when it has none;
  /// nothing without an error for an invalid `h` (its signal() call has failed already).
  std::optional<std::uint64_t> choice(SignalHandle h, std::string_view name) {
    if (!h.valid()) return std::nullopt;
    const auto raw = codec_.find_choice(h, name);
    if (!raw) {
      fail(fmt::format("{}.{}: value table has no \"{}\"", codec_.message().name,
                       codec_.signal(h).name, name));
      return std::nullopt;
    }
    return *raw;
  }
  /// Keeps `what` unless a problem was kept already.
  void fail(std::string what) {
    if (error_.empty()) error_ = std::move(what);
  }
  [[nodiscard]] const std::string& error() const { return error_; }
  [[nodiscard]] const MessageCodec& codec() const { return codec_; }

 private:
  const MessageCodec& codec_;
  std::string error_;
};

}  // namespace agw::protocol
