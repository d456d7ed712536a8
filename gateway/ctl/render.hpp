// gateway/ctl/render.hpp — everything the ctl prints, as strings (no I/O; unit-tested): the
// calibration result table, the quality verdict, progress, parameters, and the status view.
//
// Numbers: float32 values (ResultValue, ParameterValue) are printed with the fewest digits that
// read back as the same float32 ("30.1", not "30.100000381"); integral values without decimals;
// signals at the resolution their DBC factor gives (Angle 0.01 → 2 decimals).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "gateway/ctl/cal_protocol.hpp"
#include "gateway/ctl/session.hpp"
#include "gateway/ctl/status_model.hpp"

namespace agw::gateway::ctl {

/// The shortest text that reads back as the same float ("30.1", "41038", "-0.0125").
[[nodiscard]] std::string float_text(float value);

/// The fit's quality verdict (ResultIndex QUALITY, when the fit sends one).
struct Verdict {
  enum class Level : std::uint8_t { kGood, kWarning, kRefused, kUnknown };
  Level level = Level::kUnknown;
  std::string name;     ///< "GOOD", "WARNING", "REFUSED" (or the number)
  std::string details;  ///< what MOTION_WARNINGS / REFUSAL_REASON say, if sent
};

/// A fit's figures, in arrival order, with the outcome of END_OF_RESULTS.
struct FitResult {
  std::vector<Figure> figures;
  std::string outcome;  ///< Result value name of END_OF_RESULTS (ACK or a NACK_FIT_*)
  bool ack = false;
  std::uint32_t announced = 0;  ///< ResultCount
  [[nodiscard]] std::optional<float> find(std::string_view name) const;
  [[nodiscard]] std::optional<Verdict> verdict() const;
};

/// Words for a figure's value where its name calls for them: METHOD (the Method value name),
/// QUALITY, REFUSAL_REASON, MOTION_WARNINGS. Empty otherwise.
[[nodiscard]] std::string figure_note(const CalProtocol& protocol, const Figure& figure);

/// The result table: one figure per line, "  NAME  value  (note)", by the DBC's names (a figure
/// without a name as "RESULT_<index>"), then the verdict line when there is one.
[[nodiscard]] std::string result_table(const CalProtocol& protocol, const FitResult& result);
/// One JSON object: {"outcome": …, "figures": {NAME: value, …}, "quality": …}.
[[nodiscard]] std::string result_json(const CalProtocol& protocol, const FitResult& result);

/// "[##########··········]  50 %  1.50 rev" (points instead of revolutions for MULTIPOINT).
[[nodiscard]] std::string progress_bar(const Progress& p, bool points, int width = 30);
/// "progress 50 % (1.50 rev)".
[[nodiscard]] std::string progress_line(const Progress& p, bool points);

/// A READ_PARAMETER value as text (integers exact, floats shortest).
[[nodiscard]] std::string parameter_text(const ParameterReading& p);
struct ParameterRow {
  std::uint8_t index = 0;
  std::string name;
  std::optional<ParameterReading> reading;  ///< nullopt: refused (error holds the words)
  std::string error;
};
[[nodiscard]] std::string parameters_table(const std::vector<ParameterRow>& rows);
/// {"parameters": {NAME: value, …}, "refused": {NAME: "NACK…"}, "CalState": …, "SecurityState": …}
[[nodiscard]] std::string parameters_json(const std::vector<ParameterRow>& rows,
                                          std::string_view cal_state,
                                          std::string_view security_state);

/// A signal's value: "123.45 deg", "OK", "SNA" (value-table name of the raw value first).
[[nodiscard]] std::string signal_text(const SignalReading& s);
/// The multi-line view `status --watch` redraws on a terminal.
[[nodiscard]] std::string status_screen(const StatusSnapshot& s, std::string_view header);
/// One line per reading (piped output).
[[nodiscard]] std::string status_line(const StatusSnapshot& s);
/// One JSON object per reading (JSON lines).
[[nodiscard]] std::string status_json(const StatusSnapshot& s);

/// The `--timing` report: one "timing: …" line per piece (ms, "[ctl]" or "[gateway]"), then the
/// sum: the session, what it added beyond the collection and fit, the ctl's own part of that.
[[nodiscard]] std::string timing_text(const SessionTiming& t);
/// The same as one JSON object {"event": "timing", "session_ms", "collection_and_fit_ms",
/// "added_ms", "round_trips_ms", "ctl_ms", "pieces": [{"what", "ctl", "ms", "from_s", "to_s"}]};
/// from_s/to_s on CLOCK_REALTIME (steady time + realtime_offset), comparable with kernel stamps.
[[nodiscard]] std::string timing_json(const SessionTiming& t,
                                      std::chrono::nanoseconds realtime_offset);

}  // namespace agw::gateway::ctl
