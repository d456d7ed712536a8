// calib/io/calibration_json.hpp — the one reader of the Calibration JSON object that
// calibration_to_json() (params_json.hpp) writes: PARAMS.json's "calibration" and the payload of
// the gateway's calibration store (gateway/store/DESIGN.md).
//
// Contract:
//  - read_calibration_json() reads the object at `at`, field by field in the writer's order
//    (calibrated, electrical, mechanical, harmonics, table, zero_offset_deg, direction), and
//    stops at the first problem: a JsonFieldError with its IoErrc, the JSON path of the value
//    (or of the object, for a key missing under kExact) and a message without the path ("expected
//    a number, found string", "-2 is out of range [0, 10]", "missing key \"x\""). The caller
//    renders the path: a JSON pointer (PARAMS.json, with line:col) or dotted
//    (`calibration.harmonics[2].order`, the store).
//  - What every caller gets: types (true/false, numbers, integers, strings, arrays, objects), a
//    known `mechanical` name, at most kMaxHarmonics harmonics and kMaxTablePoints table points,
//    harmonic orders 1..255, direction 1 or -1.
//  - The two policies are explicit steps the caller chooses (CalibrationJsonPolicy):
//    keys — kExact: every object has exactly its keys, unknown ones (then missing ones) are
//    refused before the object's values are read; kLenient: unknown keys are ignored, a missing
//    one is reported where it is read (at its own path).
//    ranges — kParams: PARAMS.json's ranges, checked as each value is read (offsets ±5 V,
//    amplitudes (0, 10] V, beta ±π/4, coefficients and table errors ±90°, orders 1..64 and
//    unique, table points in [0, 360) ascending with gaps ≤ 30° round the turn, zero offset in
//    [0, 360), entries for a "harmonic" / "table" correction); kNone: no more than above — the
//    caller validates the result itself (the store: validate_calibration()).
#pragma once

#include <cstddef>
#include <expected>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "calib/io/error.hpp"
#include "calib/types.hpp"

namespace agw::calib::io {

/// A key as one token of a JSON pointer (RFC 6901: "~" → "~0", "/" → "~1").
[[nodiscard]] std::string json_pointer_token(std::string_view key);

/// A place in a JSON document: object keys and array indices from the root.
class JsonPath {
 public:
  [[nodiscard]] JsonPath key(std::string_view k) const;
  [[nodiscard]] JsonPath index(std::size_t i) const;
  /// RFC 6901 pointer, "/calibration/harmonics/2/order"; "" for the root.
  [[nodiscard]] std::string pointer() const;
  /// "calibration.harmonics[2].order"; "" for the root.
  [[nodiscard]] std::string dotted() const;

 private:
  std::vector<std::variant<std::string, std::size_t>> steps_;
};

struct JsonFieldError {
  IoErrc code = IoErrc::kOk;
  JsonPath path;
  std::string message;  ///< without the path
};

struct CalibrationJsonPolicy {
  enum class Keys { kExact, kLenient } keys = Keys::kExact;
  enum class Ranges { kParams, kNone } ranges = Ranges::kParams;
};
/// PARAMS.json: exact keys, PARAMS.json's ranges.
inline constexpr CalibrationJsonPolicy kParamsJsonPolicy{CalibrationJsonPolicy::Keys::kExact,
                                                         CalibrationJsonPolicy::Ranges::kParams};
/// The gateway's store: unknown keys ignored, ranges validated by the store afterwards.
inline constexpr CalibrationJsonPolicy kLenientJsonPolicy{CalibrationJsonPolicy::Keys::kLenient,
                                                          CalibrationJsonPolicy::Ranges::kNone};

[[nodiscard]] std::expected<calib::Calibration, JsonFieldError> read_calibration_json(
    const nlohmann::ordered_json& j, const JsonPath& at, const CalibrationJsonPolicy& policy);

/// The kExact key check of one object (also for a document's envelope): an object, no key
/// outside `keys` and `optional` (kUnknownKey at the key: "unknown key \"k\" (known: …)"), every
/// one of `keys` present (kMissingKey at the object).
[[nodiscard]] std::expected<void, JsonFieldError> check_exact_keys(
    const nlohmann::ordered_json& j, const JsonPath& at,
    std::initializer_list<std::string_view> keys,
    std::initializer_list<std::string_view> optional = {});

}  // namespace agw::calib::io
