// calib/io/src/params_json.cpp — PARAMS.json with nlohmann-json. nlohmann gives no positions for
// parsed values, so a small scan of the (already parsed, hence valid) text maps every JSON
// pointer to its line:col and finds duplicate keys, which nlohmann would silently merge.
#include "calib/io/params_json.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <optional>
#include <set>

namespace agw::calib::io {
namespace {

using Json = nlohmann::ordered_json;

/// Rounding slack on the 30° spacing rule: 12 points 30° apart must pass after arithmetic.
constexpr double kSpacingSlackDeg = 1e-9;

// ---- positions ------------------------------------------------------------------------------

/// Offsets of every value (member: of its key) by JSON pointer; the first duplicate key.
class JsonIndex {
 public:
  explicit JsonIndex(std::string_view text) : s_(text) {
    ws();
    value("");
  }
  [[nodiscard]] std::optional<std::size_t> offset(const std::string& pointer) const {
    const auto it = offsets_.find(pointer);
    if (it == offsets_.end()) return std::nullopt;
    return it->second;
  }
  std::optional<std::pair<std::string, std::size_t>> duplicate;

 private:
  void ws() {
    while (i_ < s_.size() && (s_[i_] == ' ' || s_[i_] == '\t' || s_[i_] == '\n' || s_[i_] == '\r'))
      ++i_;
  }
  std::string string() {  // at the opening quote
    std::string out;
    ++i_;
    while (i_ < s_.size() && s_[i_] != '"') {
      if (s_[i_] == '\\' && i_ + 1 < s_.size()) {
        out += s_[i_];
        ++i_;
      }
      out += s_[i_++];
    }
    ++i_;
    return out;
  }
  static std::string escape(const std::string& key) {
    std::string out;
    for (char c : key) {
      if (c == '~')
        out += "~0";
      else if (c == '/')
        out += "~1";
      else
        out += c;
    }
    return out;
  }
  void value(const std::string& pointer) {
    if (i_ >= s_.size()) return;
    offsets_.emplace(pointer, i_);
    if (s_[i_] == '{') {
      ++i_;
      std::set<std::string> seen;
      ws();
      while (i_ < s_.size() && s_[i_] != '}') {
        const std::size_t key_at = i_;
        const std::string key = string();
        const std::string child = pointer + "/" + escape(key);
        if (!seen.insert(key).second && !duplicate) duplicate = {child, key_at};
        ws();
        ++i_;  // ':'
        ws();
        value(child);
        offsets_[child] = key_at;  // a member is shown at its key
        ws();
        if (i_ < s_.size() && s_[i_] == ',') ++i_;
        ws();
      }
      ++i_;
    } else if (s_[i_] == '[') {
      ++i_;
      ws();
      for (std::size_t k = 0; i_ < s_.size() && s_[i_] != ']'; ++k) {
        value(pointer + "/" + std::to_string(k));
        ws();
        if (i_ < s_.size() && s_[i_] == ',') ++i_;
        ws();
      }
      ++i_;
    } else if (s_[i_] == '"') {
      string();
    } else {
      while (i_ < s_.size() && s_[i_] != ',' && s_[i_] != '}' && s_[i_] != ']' && s_[i_] != ' ' &&
             s_[i_] != '\n' && s_[i_] != '\r' && s_[i_] != '\t')
        ++i_;
    }
  }

  std::string_view s_;
  std::size_t i_ = 0;
  std::map<std::string, std::size_t> offsets_;
};

std::pair<std::size_t, std::size_t> line_col(std::string_view text, std::size_t offset) {
  offset = std::min(offset, text.size());
  std::size_t line = 1, start = 0;
  for (std::size_t k = 0; k < offset; ++k) {
    if (text[k] == '\n') {
      ++line;
      start = k + 1;
    }
  }
  return {line, offset - start + 1};
}

// ---- validation -----------------------------------------------------------------------------

class ParamsReader {
 public:
  ParamsReader(std::string_view text, std::string_view source)
      : text_(text), source_(source), index_(text) {}

  std::optional<IoError> error;
  const JsonIndex& index() const { return index_; }

  bool fail(IoErrc code, const std::string& pointer, std::string message) {
    if (error) return false;
    std::size_t line = 0, col = 0;
    // The pointer itself, or its nearest ancestor (a missing key: the object).
    std::string p = pointer;
    while (true) {
      if (const auto off = index_.offset(p)) {
        std::tie(line, col) = line_col(text_, *off);
        break;
      }
      if (p.empty()) break;
      p.resize(p.rfind('/'));
    }
    error = IoError{make_error_code(code), std::string(source_), line, col,
                    fmt::format("{}: {}", pointer.empty() ? "/" : pointer, std::move(message))};
    return false;
  }

  /// The object at `pointer` with exactly the keys `keys`.
  bool object(const Json& j, const std::string& pointer,
              std::initializer_list<std::string_view> keys,
              std::initializer_list<std::string_view> optional = {}) {
    if (!j.is_object())
      return fail(IoErrc::kWrongType, pointer,
                  fmt::format("expected an object, found {}", j.type_name()));
    for (const auto& [key, value] : j.items()) {
      const bool known = std::find(keys.begin(), keys.end(), key) != keys.end() ||
                         std::find(optional.begin(), optional.end(), key) != optional.end();
      if (!known) {
        std::string list;
        for (auto k : keys)
          list += fmt::format("{}{}", list.empty() ? "" : ", ", k);
        for (auto k : optional)
          list += fmt::format(", {}", k);
        return fail(IoErrc::kUnknownKey, pointer + "/" + key,
                    fmt::format("unknown key \"{}\" (known: {})", key, list));
      }
    }
    for (auto k : keys)
      if (!j.contains(k))
        return fail(IoErrc::kMissingKey, pointer, fmt::format("missing key \"{}\"", k));
    return true;
  }

  bool number(const Json& j, const std::string& pointer, double lo, double hi, bool hi_open,
              double& out) {
    if (!j.is_number())
      return fail(IoErrc::kWrongType, pointer,
                  fmt::format("expected a number, found {}", j.type_name()));
    const double v = j.get<double>();
    if (!std::isfinite(v) || v < lo || v > hi || (hi_open && v == hi))
      return fail(IoErrc::kOutOfRange, pointer,
                  fmt::format("{} is out of range [{}, {}{}", v, lo, hi, hi_open ? ")" : "]"));
    out = v;
    return true;
  }

  bool integer(const Json& j, const std::string& pointer, std::int64_t lo, std::int64_t hi,
               std::int64_t& out) {
    if (!j.is_number_integer())
      return fail(IoErrc::kWrongType, pointer,
                  fmt::format("expected an integer, found {}",
                              j.is_number() ? "a fraction" : j.type_name()));
    if (j.is_number_unsigned() && j.get<std::uint64_t>() > static_cast<std::uint64_t>(hi))
      return fail(IoErrc::kOutOfRange, pointer,
                  fmt::format("{} is out of range [{}, {}]", j.dump(), lo, hi));
    const auto v = j.get<std::int64_t>();
    if (v < lo || v > hi)
      return fail(IoErrc::kOutOfRange, pointer,
                  fmt::format("{} is out of range [{}, {}]", v, lo, hi));
    out = v;
    return true;
  }

  bool read(const Json& root, ParamsFile& out) {
    if (!root.is_object())
      return fail(IoErrc::kWrongType, "",
                  fmt::format("expected an object, found {}", root.type_name()));
    // Format and version first: a file of another kind or version gets that message.
    if (!root.contains("format"))
      return fail(IoErrc::kMissingKey, "",
                  "missing key \"format\" (expected \"angle-calib-params\")");
    const Json& format = root["format"];
    if (!format.is_string() || format.get<std::string>() != kParamsFormat)
      return fail(IoErrc::kUnsupportedFormat, "/format",
                  fmt::format("{} is not \"{}\"", format.dump(), kParamsFormat));
    if (!root.contains("version")) return fail(IoErrc::kMissingKey, "", "missing key \"version\"");
    const Json& version = root["version"];
    if (!version.is_number_integer() || version.get<std::int64_t>() != kParamsVersion)
      return fail(IoErrc::kUnsupportedFormat, "/version",
                  fmt::format("version {} is not supported (this build reads version {})",
                              version.dump(), kParamsVersion));
    if (!object(root, "", {"format", "version", "calibration"}, {"fit_report"})) return false;
    if (root.contains("fit_report")) {
      if (!root["fit_report"].is_object())
        return fail(IoErrc::kWrongType, "/fit_report",
                    fmt::format("expected an object, found {}", root["fit_report"].type_name()));
      out.fit_report = root["fit_report"];
    }
    return calibration(root["calibration"], "/calibration", out.calibration);
  }

  bool calibration(const Json& j, const std::string& p, calib::Calibration& c) {
    if (!object(j, p,
                {"calibrated", "electrical", "mechanical", "harmonics", "table", "zero_offset_deg",
                 "direction"}))
      return false;
    if (!j["calibrated"].is_boolean())
      return fail(IoErrc::kWrongType, p + "/calibrated",
                  fmt::format("expected true or false, found {}", j["calibrated"].type_name()));
    c.calibrated = j["calibrated"].get<bool>();

    const Json& e = j["electrical"];
    const std::string pe = p + "/electrical";
    if (!object(e, pe,
                {"offset_sin_v", "offset_cos_v", "amplitude_sin_v", "amplitude_cos_v", "beta_rad"}))
      return false;
    auto& el = c.electrical;
    constexpr double kQuarterPi = std::numbers::pi / 4;
    if (!number(e["offset_sin_v"], pe + "/offset_sin_v", -5.0, 5.0, false, el.offset_sin) ||
        !number(e["offset_cos_v"], pe + "/offset_cos_v", -5.0, 5.0, false, el.offset_cos) ||
        !number(e["amplitude_sin_v"], pe + "/amplitude_sin_v", 0.0, 10.0, false,
                el.amplitude_sin) ||
        !number(e["amplitude_cos_v"], pe + "/amplitude_cos_v", 0.0, 10.0, false,
                el.amplitude_cos) ||
        !number(e["beta_rad"], pe + "/beta_rad", -kQuarterPi, kQuarterPi, false, el.beta_rad))
      return false;
    if (el.amplitude_sin == 0.0)
      return fail(IoErrc::kOutOfRange, pe + "/amplitude_sin_v", "must be > 0");
    if (el.amplitude_cos == 0.0)
      return fail(IoErrc::kOutOfRange, pe + "/amplitude_cos_v", "must be > 0");

    const Json& mech = j["mechanical"];
    if (!mech.is_string())
      return fail(IoErrc::kWrongType, p + "/mechanical",
                  fmt::format("expected a string, found {}", mech.type_name()));
    const std::string m = mech.get<std::string>();
    if (m == "none")
      c.mechanical = calib::MechanicalCorrection::kNone;
    else if (m == "harmonic")
      c.mechanical = calib::MechanicalCorrection::kHarmonic;
    else if (m == "table")
      c.mechanical = calib::MechanicalCorrection::kTable;
    else
      return fail(IoErrc::kInvalidValue, p + "/mechanical",
                  fmt::format("\"{}\" is not one of \"none\", \"harmonic\", \"table\"", m));

    if (!harmonics(j["harmonics"], p + "/harmonics", c.harmonics)) return false;
    if (!table(j["table"], p + "/table", c.table)) return false;
    if (c.mechanical == calib::MechanicalCorrection::kHarmonic && c.harmonics.count == 0)
      return fail(IoErrc::kInvalidValue, p + "/harmonics",
                  "mechanical is \"harmonic\" but there are no harmonics");
    if (c.mechanical == calib::MechanicalCorrection::kTable && c.table.count == 0)
      return fail(IoErrc::kInvalidValue, p + "/table",
                  "mechanical is \"table\" but the table is empty");

    // One turn, as calib::calibrate() and the gateway produce it.
    if (!number(j["zero_offset_deg"], p + "/zero_offset_deg", 0.0, 360.0, true, c.zero_offset_deg))
      return false;
    std::int64_t dir = 0;
    if (!integer(j["direction"], p + "/direction", -1, 1, dir)) return false;
    if (dir == 0) return fail(IoErrc::kOutOfRange, p + "/direction", "must be 1 or -1");
    c.direction = static_cast<std::int8_t>(dir);
    return true;
  }

  bool harmonics(const Json& j, const std::string& p, calib::HarmonicCorrection& h) {
    if (!j.is_array())
      return fail(IoErrc::kWrongType, p, fmt::format("expected an array, found {}", j.type_name()));
    if (j.size() > calib::kMaxHarmonics)
      return fail(IoErrc::kOutOfRange, p,
                  fmt::format("{} harmonics, at most {}", j.size(), calib::kMaxHarmonics));
    h = {};
    for (std::size_t k = 0; k < j.size(); ++k) {
      const std::string pk = fmt::format("{}/{}", p, k);
      if (!object(j[k], pk, {"order", "cos_deg", "sin_deg"})) return false;
      std::int64_t order = 0;
      // Orders the run-time path evaluates (AngleProcessor ignores others as "not calibrated").
      if (!integer(j[k]["order"], pk + "/order", 1, calib::kMaxHarmonicOrder, order)) return false;
      for (std::size_t i = 0; i < k; ++i)
        if (h.order[i] == order)
          return fail(IoErrc::kInvalidValue, pk + "/order",
                      fmt::format("order {} appears twice (also {}/{}): orders must be unique",
                                  order, p, i));
      h.order[k] = static_cast<std::uint8_t>(order);
      if (!number(j[k]["cos_deg"], pk + "/cos_deg", -90.0, 90.0, false, h.cos_coef[k]) ||
          !number(j[k]["sin_deg"], pk + "/sin_deg", -90.0, 90.0, false, h.sin_coef[k]))
        return false;
      h.count = static_cast<std::uint8_t>(k + 1);
    }
    return true;
  }

  bool table(const Json& j, const std::string& p, calib::MultipointTable& t) {
    if (!j.is_array())
      return fail(IoErrc::kWrongType, p, fmt::format("expected an array, found {}", j.type_name()));
    if (j.size() > calib::kMaxTablePoints)
      return fail(IoErrc::kOutOfRange, p,
                  fmt::format("{} points, at most {}", j.size(), calib::kMaxTablePoints));
    t = {};
    for (std::size_t k = 0; k < j.size(); ++k) {
      const std::string pk = fmt::format("{}/{}", p, k);
      if (!object(j[k], pk, {"measured_deg", "error_deg"})) return false;
      if (!number(j[k]["measured_deg"], pk + "/measured_deg", 0.0, 360.0, true,
                  t.measured_deg[k]) ||
          !number(j[k]["error_deg"], pk + "/error_deg", -90.0, 90.0, false, t.error_deg[k]))
        return false;
      if (k > 0) {
        const double gap = t.measured_deg[k] - t.measured_deg[k - 1];
        if (!(gap > 0.0))
          return fail(
              IoErrc::kInvalidValue, pk + "/measured_deg",
              fmt::format("{} does not ascend from {}: the table must be in ascending order",
                          t.measured_deg[k], t.measured_deg[k - 1]));
        if (gap > kMaxTableSpacingDeg + kSpacingSlackDeg)
          return fail(
              IoErrc::kInvalidValue, pk + "/measured_deg",
              fmt::format("{:.6g} deg after the previous point: spacing above {} deg is refused",
                          gap, kMaxTableSpacingDeg));
      }
      t.count = static_cast<std::uint16_t>(k + 1);
    }
    if (t.count > 0) {
      const double wrap = 360.0 - t.measured_deg[t.count - 1] + t.measured_deg[0];
      if (wrap > kMaxTableSpacingDeg + kSpacingSlackDeg)
        return fail(
            IoErrc::kInvalidValue, fmt::format("{}/{}", p, t.count - 1),
            fmt::format("{:.6g} deg from the last point round to the first: spacing above {} "
                        "deg is refused",
                        wrap, kMaxTableSpacingDeg));
    }
    return true;
  }

 private:
  std::string_view text_;
  std::string_view source_;
  JsonIndex index_;
};

}  // namespace

std::expected<ParamsFile, IoError> parse_params_json(std::string_view text,
                                                     std::string_view source) {
  Json root;
  try {
    root = Json::parse(text);
  } catch (const Json::parse_error& e) {
    // e.byte is the 1-based offset of the byte where parsing stopped.
    const auto [line, col] = line_col(text, e.byte > 0 ? e.byte - 1 : 0);
    std::string what = e.what();
    if (const auto at = what.find("syntax error"); at != std::string::npos) what = what.substr(at);
    return std::unexpected(
        IoError{make_error_code(IoErrc::kSyntax), std::string(source), line, col, what});
  }
  ParamsReader reader(text, source);
  if (const auto& dup = reader.index().duplicate) {
    const auto [line, col] = line_col(text, dup->second);
    return std::unexpected(IoError{make_error_code(IoErrc::kInvalidValue), std::string(source),
                                   line, col, fmt::format("{}: duplicate key", dup->first)});
  }
  ParamsFile out;
  if (!reader.read(root, out)) return std::unexpected(*reader.error);
  return out;
}

std::expected<ParamsFile, IoError> read_params_json(const std::filesystem::path& path) {
  auto text = common::read_text_file(path);
  if (!text) return std::unexpected(to_io_error(std::move(text.error())));
  return parse_params_json(*text, path.string());
}

Json calibration_to_json(const calib::Calibration& c) {
  Json cal;
  cal["calibrated"] = c.calibrated;
  cal["electrical"] = {{"offset_sin_v", c.electrical.offset_sin},
                       {"offset_cos_v", c.electrical.offset_cos},
                       {"amplitude_sin_v", c.electrical.amplitude_sin},
                       {"amplitude_cos_v", c.electrical.amplitude_cos},
                       {"beta_rad", c.electrical.beta_rad}};
  switch (c.mechanical) {
    case calib::MechanicalCorrection::kNone:
      cal["mechanical"] = "none";
      break;
    case calib::MechanicalCorrection::kHarmonic:
      cal["mechanical"] = "harmonic";
      break;
    case calib::MechanicalCorrection::kTable:
      cal["mechanical"] = "table";
      break;
    default:
      cal["mechanical"] = "invalid";
  }
  cal["harmonics"] = Json::array();
  for (std::size_t k = 0; k < std::min<std::size_t>(c.harmonics.count, calib::kMaxHarmonics); ++k)
    cal["harmonics"].push_back({{"order", c.harmonics.order[k]},
                                {"cos_deg", c.harmonics.cos_coef[k]},
                                {"sin_deg", c.harmonics.sin_coef[k]}});
  cal["table"] = Json::array();
  for (std::size_t k = 0; k < std::min<std::size_t>(c.table.count, calib::kMaxTablePoints); ++k)
    cal["table"].push_back(
        {{"measured_deg", c.table.measured_deg[k]}, {"error_deg", c.table.error_deg[k]}});
  cal["zero_offset_deg"] = c.zero_offset_deg;
  cal["direction"] = static_cast<int>(c.direction);
  return cal;
}

std::string params_to_json(const ParamsFile& params) {
  Json j;
  j["format"] = kParamsFormat;
  j["version"] = kParamsVersion;
  j["calibration"] = calibration_to_json(params.calibration);
  j["fit_report"] = params.fit_report.is_object() ? params.fit_report : Json::object();
  return j.dump(2) + "\n";
}

std::expected<void, IoError> write_params_json(const std::filesystem::path& path,
                                               const ParamsFile& params) {
  const std::string text = params_to_json(params);
  auto file = common::AtomicTextFile::create(path);
  if (!file) return std::unexpected(to_io_error(std::move(file.error())));
  file->write(text);
  auto ok = file->commit();
  if (!ok) return std::unexpected(to_io_error(std::move(ok.error())));
  return {};
}

}  // namespace agw::calib::io
