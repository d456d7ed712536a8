// protocol/tools/frame_report.hpp — what `dbc-tool decode` prints for one candump record (a text
// line in the style of `cantools decode --single-line`, or one JSON object), and what
// `dbc-tool dump` prints for a message.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "protocol/candump.hpp"
#include "protocol/codec.hpp"

namespace agw::protocol::tools {

/// Formats candump records, decoded, into a caller's buffer. Everything a line needs per
/// message and signal (names, units, resolution, JSON keys) is prepared once, and frames are
/// decoded into a reusable DecodedFrame: appending a line allocates nothing once `out` has
/// grown (except for the rare lines of a message with two signals of one name in JSON, and
/// undecodable frames, whose reason is a formatted text).
class FrameFormatter {
 public:
  /// `db` must outlive the formatter.
  explicit FrameFormatter(const DatabaseCodec& db);

  /// `(ts) if 190#… :: AngleData(Crc: 83, Status: 'OK', Angle: 123.45 deg, …)` without a line
  /// break; unknown ids, remote/error frames and undecodable frames say so after `::`.
  void append_text(std::string& out, const CandumpRecord& record);

  /// {"time", "interface", "id", "extended", "data", "name", "signals": {name: number} (DBC
  /// order), "choices": {name: text}, "notes": [...]} or with "error" instead of the signals;
  /// remote frames have "remote": true. Non-finite values are null in "signals" and named in
  /// "non_finite" ("nan", "inf", "-inf"). Numbers and strings are written as nlohmann-json
  /// writes them. No line break.
  void append_json(std::string& out, const CandumpRecord& record);

 private:
  struct SignalText {
    std::string name;         ///< display name
    std::string json_name;    ///< the display name as a JSON string, quoted
    std::string unit_suffix;  ///< " unit", or empty
    int decimals = -1;        ///< fixed decimals of the value; -1: shortest exact form
  };
  struct MessageText {
    std::string name;
    std::vector<SignalText> signals;  ///< by signal index
    bool duplicate_names = false;     ///< two signals with one display name
  };

  [[nodiscard]] const MessageText& text_of(const MessageCodec& codec) const;
  static void append_prefix(std::string& out, const CandumpRecord& record);
  static void append_physical(std::string& out, const SignalText& text, double value);
  /// Calls sink(note) for every note on frame_ (mux values without signals, short payloads).
  template <typename Sink>
  void visit_notes(const MessageCodec& codec, const MessageText& text, std::size_t payload_size,
                   Sink&& sink);
  void append_json_notes(std::string& out, const MessageCodec& codec, const MessageText& text,
                         std::size_t payload_size);
  void append_signals_with_duplicate_names(std::string& out, const MessageCodec& codec,
                                           const MessageText& text, std::size_t payload_size);

  const DatabaseCodec& db_;
  std::vector<MessageText> messages_;  ///< parallel to db_.messages()
  DecodedFrame frame_;
  std::string note_;
};

/// The layout of one message as text: bit tables (one per multiplexer branch), signals, choices.
[[nodiscard]] std::string dump_message(const MessageCodec& codec, const dbc::Database& db);

/// Whether the message is sent as CAN FD (VFrameFormat *CAN_FD, or longer than 8 bytes).
[[nodiscard]] bool is_fd_message(const dbc::Message& message, const dbc::Database& db);

}  // namespace agw::protocol::tools
