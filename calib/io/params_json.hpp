// calib/io/params_json.hpp — PARAMS.json: a calib::Calibration plus a free-form fit report.
//   {
//     "format": "angle-calib-params", "version": 1,
//     "calibration": {
//       "calibrated": true,
//       "electrical": {"offset_sin_v": …, "offset_cos_v": …, "amplitude_sin_v": …,
//                      "amplitude_cos_v": …, "beta_rad": …},
//       "mechanical": "none" | "harmonic" | "table",
//       "harmonics": [{"order": 1, "cos_deg": …, "sin_deg": …}, …],
//       "table": [{"measured_deg": …, "error_deg": …}, …],
//       "zero_offset_deg": … (in [0, 360)), "direction": 1 | -1
//     },
//     "fit_report": { … }            // optional, any object (quality figures)
//   }
// Reading is strict: a missing or unknown key, a wrong type, a value out of range, harmonic
// orders not unique, a table not ascending or with a gap above 30° (wrap-around included), a
// "harmonic"/"table" correction without entries — each an IoError with file:line:col of the
// offending key and its JSON pointer (the "calibration" object is read by calibration_json.hpp
// with kParamsJsonPolicy). Numbers are written with 17 significant digits, so a Calibration
// reads back bit-identical.
#pragma once

#include <expected>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "calib/io/error.hpp"
#include "calib/multipoint_table.hpp"
#include "calib/types.hpp"

namespace agw::calib::io {

inline constexpr std::string_view kParamsFormat = "angle-calib-params";
inline constexpr int kParamsVersion = 1;
/// The table spacing limit of agw_calib (TI SLYA036), checked on reading.
inline constexpr double kMaxTableSpacingDeg = calib::kMaxTableSpacingDeg;

struct ParamsFile {
  calib::Calibration calibration{};
  nlohmann::ordered_json fit_report = nlohmann::ordered_json::object();
};

[[nodiscard]] std::expected<ParamsFile, IoError> read_params_json(
    const std::filesystem::path& path);
[[nodiscard]] std::expected<ParamsFile, IoError> parse_params_json(std::string_view text,
                                                                   std::string_view source);

/// The "calibration" object above, keys in that order: the one writer of a Calibration in JSON
/// (PARAMS.json and the gateway's calibration store, gateway/store/DESIGN.md, whose stored
/// files depend on these bytes). At most kMaxHarmonics harmonics and kMaxTablePoints table
/// points are written; a `mechanical` value outside the enumeration is written "invalid".
[[nodiscard]] nlohmann::ordered_json calibration_to_json(const calib::Calibration& calibration);

/// The document text (pretty-printed, keys in the order above).
[[nodiscard]] std::string params_to_json(const ParamsFile& params);
/// Written atomically (complete or not at all).
[[nodiscard]] std::expected<void, IoError> write_params_json(const std::filesystem::path& path,
                                                             const ParamsFile& params);

}  // namespace agw::calib::io
