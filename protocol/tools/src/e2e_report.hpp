// protocol/tools/src/e2e_report.hpp — `dbc-tool decode --e2e`: an AUTOSAR E2E Profile 11 receiver
// (protocol::E2EChecker) for every E2E-protected message of the DBC and interface, the check
// state of each frame as text or JSON, and a summary of the counts per message.
#pragma once

#include <cstdint>
#include <expected>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <tuple>
#include <vector>

#include "protocol/candump.hpp"
#include "protocol/codec.hpp"
#include "protocol/dbc/model.hpp"
#include "protocol/e2e.hpp"

namespace agw::protocol::tools {

class E2EReport {
 public:
  /// The receivers' configurations from the DBC (protocol::bind_e2e). Messages whose E2E
  /// declaration is broken are not checked; problems() says why.
  [[nodiscard]] static E2EReport build(const dbc::Database& database, const DatabaseCodec& codec);

  [[nodiscard]] const std::vector<std::string>& problems() const noexcept { return problems_; }

  /// Checks the frame when it is a data frame of a protected message and appends the check state
  /// to its decode line (" :: E2E P11 OK (counter 3)", " :: E2E P11 ERROR wrong CRC (Crc 0x86,
  /// expected 0xFA)", …) or JSON object ("e2e": {"profile": "P11", "status": "OK",
  /// "counter": 3, "delta": 1}, plus "error", "crc", "expected_crc" for ERROR). Each
  /// (interface, message) pair has its own receiver, starting as E2E_P11CheckInit leaves it.
  /// `line` ends with the frame's decode line; the check state is appended to it.
  void annotate(const CandumpRecord& record, std::string& line);
  /// `out` ends with the frame's JSON object (its closing '}'): the "e2e" member is inserted as
  /// its last member.
  void annotate_json(const CandumpRecord& record, std::string& out);

  /// One line per (interface, message) checked: "vcan0 AngleData: 7487 frames: 7487 OK, …".
  [[nodiscard]] std::vector<std::string> summary() const;

 private:
  struct Protected {
    std::string name;
    E2EConfig config;
  };
  using Key = std::tuple<std::string, std::uint32_t, bool>;  // interface, id, extended

  [[nodiscard]] const Protected* find(const CanFrame& frame) const noexcept;
  [[nodiscard]] std::optional<E2ECheckResult> check(const CandumpRecord& record);
  [[nodiscard]] std::string text(const CandumpRecord& record, const E2ECheckResult& r) const;
  [[nodiscard]] static nlohmann::ordered_json json(const E2ECheckResult& r);

  std::map<std::pair<std::uint32_t, bool>, Protected> messages_;
  std::map<Key, E2EChecker> receivers_;
  std::vector<std::string> problems_;
};

/// `dbc-tool encode --e2e COUNTER`: the message's E2E configuration and the E2E signals the
/// protection writes (Crc, AliveCounter, DataIdNibble), which the caller encodes as 0 first.
struct E2EEncoding {
  E2EConfig config;
  std::vector<SignalHandle> written;
};
/// Errors: the message is not E2E protected, its declaration is broken, or one of the signals
/// the protection writes is among `given` (the values the user gave).
[[nodiscard]] std::expected<E2EEncoding, std::string> e2e_encoding(
    const dbc::Database& database, const MessageCodec& message, std::span<const SignalValue> given);

}  // namespace agw::protocol::tools
