// calib/io/src/calibration_json.cpp — the Calibration JSON reader (see calibration_json.hpp).
#include "calib/io/calibration_json.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <optional>
#include <utility>

#include "calib/multipoint_table.hpp"

namespace agw::calib::io {

std::string json_pointer_token(std::string_view key) {
  std::string out;
  for (const char c : key) {
    if (c == '~')
      out += "~0";
    else if (c == '/')
      out += "~1";
    else
      out += c;
  }
  return out;
}

JsonPath JsonPath::key(std::string_view k) const {
  JsonPath p = *this;
  p.steps_.emplace_back(std::string(k));
  return p;
}

JsonPath JsonPath::index(std::size_t i) const {
  JsonPath p = *this;
  p.steps_.emplace_back(i);
  return p;
}

std::string JsonPath::pointer() const {
  std::string out;
  for (const auto& step : steps_) {
    out += '/';
    if (const auto* i = std::get_if<std::size_t>(&step)) {
      out += std::to_string(*i);
      continue;
    }
    out += json_pointer_token(std::get<std::string>(step));
  }
  return out;
}

std::string JsonPath::dotted() const {
  std::string out;
  for (const auto& step : steps_) {
    if (const auto* i = std::get_if<std::size_t>(&step)) {
      out += fmt::format("[{}]", *i);
    } else {
      if (!out.empty()) out += '.';
      out += std::get<std::string>(step);
    }
  }
  return out;
}

std::expected<void, JsonFieldError> check_exact_keys(
    const nlohmann::ordered_json& j, const JsonPath& at,
    std::initializer_list<std::string_view> keys,
    std::initializer_list<std::string_view> optional) {
  if (!j.is_object())
    return std::unexpected(JsonFieldError{
        IoErrc::kWrongType, at, fmt::format("expected an object, found {}", j.type_name())});
  for (const auto& [key, value] : j.items()) {
    const bool known = std::find(keys.begin(), keys.end(), key) != keys.end() ||
                       std::find(optional.begin(), optional.end(), key) != optional.end();
    if (!known) {
      std::string list;
      for (auto k : keys)
        list += fmt::format("{}{}", list.empty() ? "" : ", ", k);
      for (auto k : optional)
        list += fmt::format(", {}", k);
      return std::unexpected(
          JsonFieldError{IoErrc::kUnknownKey, at.key(key),
                         fmt::format("unknown key \"{}\" (known: {})", key, list)});
    }
  }
  for (auto k : keys)
    if (!j.contains(k))
      return std::unexpected(
          JsonFieldError{IoErrc::kMissingKey, at, fmt::format("missing key \"{}\"", k)});
  return {};
}

namespace {

using Json = nlohmann::ordered_json;
using Keys = CalibrationJsonPolicy::Keys;
using Ranges = CalibrationJsonPolicy::Ranges;

/// Rounding slack on the 30° spacing rule: 12 points 30° apart must pass after arithmetic.
constexpr double kSpacingSlackDeg = 1e-9;

/// Reads one Calibration object, keeping the first problem.
class Reader {
 public:
  explicit Reader(const CalibrationJsonPolicy& policy) : policy_(policy) {}

  std::optional<JsonFieldError> error;

  bool fail(IoErrc code, const JsonPath& at, std::string message) {
    if (!error) error = JsonFieldError{code, at, std::move(message)};
    return false;
  }

  /// The object at `at` with the keys `keys`, as the key policy checks it.
  bool object(const Json& j, const JsonPath& at, std::initializer_list<std::string_view> keys) {
    if (policy_.keys == Keys::kExact) {
      auto checked = check_exact_keys(j, at, keys);
      if (!checked)
        return fail(checked.error().code, checked.error().path, checked.error().message);
      return true;
    }
    if (!j.is_object())
      return fail(IoErrc::kWrongType, at,
                  fmt::format("expected an object, found {}", j.type_name()));
    return true;
  }

  /// The member `key` of the object `j` (at `at`); nullptr (and the error) when missing.
  const Json* member(const Json& j, const JsonPath& at, std::string_view key) {
    const auto it = j.find(key);
    if (it == j.end()) {
      fail(IoErrc::kMissingKey, at.key(key), "missing");  // kLenient only: kExact checked keys
      return nullptr;
    }
    return &*it;
  }

  /// A number; in [lo, hi] (or [lo, hi) when hi_open) when `ranged`.
  bool number_value(const Json& j, const JsonPath& at, bool ranged, double lo, double hi,
                    bool hi_open, double& out) {
    if (!j.is_number())
      return fail(IoErrc::kWrongType, at,
                  fmt::format("expected a number, found {}", j.type_name()));
    const double v = j.get<double>();
    if (ranged && (!std::isfinite(v) || v < lo || v > hi || (hi_open && v == hi)))
      return fail(IoErrc::kOutOfRange, at,
                  fmt::format("{} is out of range [{}, {}{}", v, lo, hi, hi_open ? ")" : "]"));
    out = v;
    return true;
  }
  /// The member `key` of `object` as a number, in range under kParams.
  bool number(const Json& object, const JsonPath& at, std::string_view key, double lo, double hi,
              bool hi_open, double& out) {
    const Json* j = member(object, at, key);
    return j != nullptr && number_value(*j, at.key(key), params(), lo, hi, hi_open, out);
  }

  bool integer(const Json& j, const JsonPath& at, std::int64_t lo, std::int64_t hi,
               std::int64_t& out) {
    if (!j.is_number_integer())
      return fail(IoErrc::kWrongType, at,
                  fmt::format("expected an integer, found {}",
                              j.is_number() ? "a fraction" : j.type_name()));
    if (j.is_number_unsigned() && j.get<std::uint64_t>() > static_cast<std::uint64_t>(hi))
      return fail(IoErrc::kOutOfRange, at,
                  fmt::format("{} is out of range [{}, {}]", j.dump(), lo, hi));
    const auto v = j.get<std::int64_t>();
    if (v < lo || v > hi)
      return fail(IoErrc::kOutOfRange, at, fmt::format("{} is out of range [{}, {}]", v, lo, hi));
    out = v;
    return true;
  }

  [[nodiscard]] bool params() const { return policy_.ranges == Ranges::kParams; }

  bool calibration(const Json& j, const JsonPath& p, calib::Calibration& c) {
    if (!object(j, p,
                {"calibrated", "electrical", "mechanical", "harmonics", "table", "zero_offset_deg",
                 "direction"}))
      return false;
    const Json* calibrated = member(j, p, "calibrated");
    if (calibrated == nullptr) return false;
    if (!calibrated->is_boolean())
      return fail(IoErrc::kWrongType, p.key("calibrated"),
                  fmt::format("expected true or false, found {}", calibrated->type_name()));
    c.calibrated = calibrated->get<bool>();

    const Json* e = member(j, p, "electrical");
    if (e == nullptr) return false;
    const JsonPath pe = p.key("electrical");
    if (!object(*e, pe,
                {"offset_sin_v", "offset_cos_v", "amplitude_sin_v", "amplitude_cos_v", "beta_rad"}))
      return false;
    auto& el = c.electrical;
    constexpr double kQuarterPi = std::numbers::pi / 4;
    if (!number(*e, pe, "offset_sin_v", -5.0, 5.0, false, el.offset_sin) ||
        !number(*e, pe, "offset_cos_v", -5.0, 5.0, false, el.offset_cos) ||
        !number(*e, pe, "amplitude_sin_v", 0.0, 10.0, false, el.amplitude_sin) ||
        !number(*e, pe, "amplitude_cos_v", 0.0, 10.0, false, el.amplitude_cos) ||
        !number(*e, pe, "beta_rad", -kQuarterPi, kQuarterPi, false, el.beta_rad))
      return false;
    if (params() && el.amplitude_sin == 0.0)
      return fail(IoErrc::kOutOfRange, pe.key("amplitude_sin_v"), "must be > 0");
    if (params() && el.amplitude_cos == 0.0)
      return fail(IoErrc::kOutOfRange, pe.key("amplitude_cos_v"), "must be > 0");

    const Json* mech = member(j, p, "mechanical");
    if (mech == nullptr) return false;
    if (!mech->is_string())
      return fail(IoErrc::kWrongType, p.key("mechanical"),
                  fmt::format("expected a string, found {}", mech->type_name()));
    const std::string& m = mech->get_ref<const std::string&>();
    if (m == "none")
      c.mechanical = calib::MechanicalCorrection::kNone;
    else if (m == "harmonic")
      c.mechanical = calib::MechanicalCorrection::kHarmonic;
    else if (m == "table")
      c.mechanical = calib::MechanicalCorrection::kTable;
    else
      return fail(IoErrc::kInvalidValue, p.key("mechanical"),
                  fmt::format("\"{}\" is not one of \"none\", \"harmonic\", \"table\"", m));

    const Json* h = member(j, p, "harmonics");
    if (h == nullptr || !harmonics(*h, p.key("harmonics"), c.harmonics)) return false;
    const Json* t = member(j, p, "table");
    if (t == nullptr || !table(*t, p.key("table"), c.table)) return false;
    if (params() && c.mechanical == calib::MechanicalCorrection::kHarmonic &&
        c.harmonics.count == 0)
      return fail(IoErrc::kInvalidValue, p.key("harmonics"),
                  "mechanical is \"harmonic\" but there are no harmonics");
    if (params() && c.mechanical == calib::MechanicalCorrection::kTable && c.table.count == 0)
      return fail(IoErrc::kInvalidValue, p.key("table"),
                  "mechanical is \"table\" but the table is empty");

    // One turn, as calib::calibrate() and the gateway produce it.
    if (!number(j, p, "zero_offset_deg", 0.0, 360.0, true, c.zero_offset_deg)) return false;
    const Json* direction = member(j, p, "direction");
    if (direction == nullptr) return false;
    std::int64_t dir = 0;
    if (!integer(*direction, p.key("direction"), -1, 1, dir)) return false;
    if (dir == 0) return fail(IoErrc::kOutOfRange, p.key("direction"), "must be 1 or -1");
    c.direction = static_cast<std::int8_t>(dir);
    return true;
  }

  bool harmonics(const Json& j, const JsonPath& p, calib::HarmonicCorrection& h) {
    if (!j.is_array())
      return fail(IoErrc::kWrongType, p, fmt::format("expected an array, found {}", j.type_name()));
    if (j.size() > calib::kMaxHarmonics)
      return fail(IoErrc::kOutOfRange, p,
                  fmt::format("{} harmonics, at most {}", j.size(), calib::kMaxHarmonics));
    h = {};
    for (std::size_t k = 0; k < j.size(); ++k) {
      const JsonPath pk = p.index(k);
      if (!object(j[k], pk, {"order", "cos_deg", "sin_deg"})) return false;
      const Json* order_json = member(j[k], pk, "order");
      if (order_json == nullptr) return false;
      std::int64_t order = 0;
      // PARAMS.json: the orders the run-time path evaluates (AngleProcessor ignores others as
      // "not calibrated"); otherwise what the Calibration holds.
      const std::int64_t max_order = params() ? calib::kMaxHarmonicOrder : 255;
      if (!integer(*order_json, pk.key("order"), 1, max_order, order)) return false;
      if (params()) {
        for (std::size_t i = 0; i < k; ++i)
          if (h.order[i] == order)
            return fail(IoErrc::kInvalidValue, pk.key("order"),
                        fmt::format("order {} appears twice (also {}): orders must be unique",
                                    order, p.index(i).pointer()));
      }
      h.order[k] = static_cast<std::uint8_t>(order);
      if (!number(j[k], pk, "cos_deg", -90.0, 90.0, false, h.cos_coef[k]) ||
          !number(j[k], pk, "sin_deg", -90.0, 90.0, false, h.sin_coef[k]))
        return false;
      h.count = static_cast<std::uint8_t>(k + 1);
    }
    return true;
  }

  bool table(const Json& j, const JsonPath& p, calib::MultipointTable& t) {
    if (!j.is_array())
      return fail(IoErrc::kWrongType, p, fmt::format("expected an array, found {}", j.type_name()));
    if (j.size() > calib::kMaxTablePoints)
      return fail(IoErrc::kOutOfRange, p,
                  fmt::format("{} points, at most {}", j.size(), calib::kMaxTablePoints));
    t = {};
    for (std::size_t k = 0; k < j.size(); ++k) {
      const JsonPath pk = p.index(k);
      if (!object(j[k], pk, {"measured_deg", "error_deg"})) return false;
      if (!number(j[k], pk, "measured_deg", 0.0, 360.0, true, t.measured_deg[k]) ||
          !number(j[k], pk, "error_deg", -90.0, 90.0, false, t.error_deg[k]))
        return false;
      if (params() && k > 0) {
        const double gap = t.measured_deg[k] - t.measured_deg[k - 1];
        if (!(gap > 0.0))
          return fail(
              IoErrc::kInvalidValue, pk.key("measured_deg"),
              fmt::format("{} does not ascend from {}: the table must be in ascending order",
                          t.measured_deg[k], t.measured_deg[k - 1]));
        if (gap > calib::kMaxTableSpacingDeg + kSpacingSlackDeg)
          return fail(
              IoErrc::kInvalidValue, pk.key("measured_deg"),
              fmt::format("{:.6g} deg after the previous point: spacing above {} deg is refused",
                          gap, calib::kMaxTableSpacingDeg));
      }
      t.count = static_cast<std::uint16_t>(k + 1);
    }
    if (params() && t.count > 0) {
      const double wrap = 360.0 - t.measured_deg[t.count - 1] + t.measured_deg[0];
      if (wrap > calib::kMaxTableSpacingDeg + kSpacingSlackDeg)
        return fail(
            IoErrc::kInvalidValue, p.index(t.count - 1),
            fmt::format("{:.6g} deg from the last point round to the first: spacing above {} "
                        "deg is refused",
                        wrap, calib::kMaxTableSpacingDeg));
    }
    return true;
  }

 private:
  CalibrationJsonPolicy policy_;
};

}  // namespace

std::expected<calib::Calibration, JsonFieldError> read_calibration_json(
    const nlohmann::ordered_json& j, const JsonPath& at, const CalibrationJsonPolicy& policy) {
  Reader reader(policy);
  calib::Calibration c;
  if (!reader.calibration(j, at, c)) return std::unexpected(std::move(*reader.error));
  return c;
}

}  // namespace agw::calib::io
