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

#include "calib/io/calibration_json.hpp"

namespace agw::calib::io {
namespace {

using Json = nlohmann::ordered_json;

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
        const std::string child = pointer + "/" + json_pointer_token(key);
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

// ---- the document (the calibration object: calibration_json.hpp) ----------------------------

class ParamsReader {
 public:
  ParamsReader(std::string_view text, std::string_view source)
      : text_(text), source_(source), index_(text) {}

  std::optional<IoError> error;
  const JsonIndex& index() const { return index_; }

  bool fail(const JsonFieldError& e) { return fail(e.code, e.path.pointer(), e.message); }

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
    if (auto keys = check_exact_keys(root, JsonPath(), {"format", "version", "calibration"},
                                     {"fit_report"});
        !keys)
      return fail(keys.error());
    if (root.contains("fit_report")) {
      if (!root["fit_report"].is_object())
        return fail(IoErrc::kWrongType, "/fit_report",
                    fmt::format("expected an object, found {}", root["fit_report"].type_name()));
      out.fit_report = root["fit_report"];
    }
    auto calibration = read_calibration_json(root["calibration"], JsonPath().key("calibration"),
                                             kParamsJsonPolicy);
    if (!calibration) return fail(calibration.error());
    out.calibration = *calibration;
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
