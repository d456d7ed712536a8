// protocol/tools/frame_report.hpp — what `dbc-tool decode` prints for one candump record: a text
// line in the style of `cantools decode --single-line`, or one JSON object.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "protocol/candump.hpp"
#include "protocol/codec.hpp"

namespace agw::protocol {

/// `(ts) if 190#… :: AngleData(Crc: 83, Status: 'OK', Angle: 123.45 deg, …)`; unknown ids,
/// remote/error frames and undecodable frames say so after `::`.
[[nodiscard]] std::string report_text(const CandumpRecord& record, const DatabaseCodec& db);

/// {"time", "interface", "id", "extended", "data", "name", "signals": {name: number} (DBC order),
///  "choices": {name: text}, "notes": [...]} or with "error" instead of the signals; remote
///  frames have "remote": true.
/// Non-finite values are null in "signals" and named in "non_finite" ("nan", "inf", "-inf").
[[nodiscard]] nlohmann::ordered_json report_json(const CandumpRecord& record,
                                                 const DatabaseCodec& db);

/// The layout of one message as text: bit tables (one per multiplexer branch), signals, choices.
[[nodiscard]] std::string dump_message(const MessageCodec& codec, const dbc::Database& db);

/// Whether the message is sent as CAN FD (VFrameFormat *CAN_FD, or longer than 8 bytes).
[[nodiscard]] bool is_fd_message(const dbc::Message& message, const dbc::Database& db);

}  // namespace agw::protocol
