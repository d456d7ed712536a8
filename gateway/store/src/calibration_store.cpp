// CalibrationStore: JSON payload + "sha256 <hex>" trailer, written through FileSystem atomically.
#include "gateway/store/calibration_store.hpp"

#include <fmt/format.h>
#include <openssl/evp.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <utility>

#include "calib/io/calibration_json.hpp"
#include "calib/io/params_json.hpp"

namespace agw::gateway::store {
namespace {

using json = nlohmann::ordered_json;

constexpr std::string_view kTrailerPrefix = "sha256 ";
constexpr std::size_t kDigestHexLength = 64;

std::string sha256_hex(std::string_view bytes) {
  std::array<unsigned char, EVP_MAX_MD_SIZE> digest{};
  unsigned int length = 0;
  if (EVP_Digest(bytes.data(), bytes.size(), digest.data(), &length, EVP_sha256(), nullptr) != 1 ||
      length != 32) {
    return {};  // never matches a stored digest: the file reads as corrupt, not as valid
  }
  std::string hex;
  hex.reserve(kDigestHexLength);
  for (unsigned i = 0; i < length; ++i)
    hex += fmt::format("{:02x}", digest[i]);
  return hex;
}

struct LineColumn {
  std::size_t line = 1;
  std::size_t column = 1;
};

LineColumn line_column(std::string_view text, std::size_t offset) {
  LineColumn lc;
  offset = std::min(offset, text.size());
  for (std::size_t i = 0; i < offset; ++i) {
    if (text[i] == '\n') {
      ++lc.line;
      lc.column = 1;
    } else {
      ++lc.column;
    }
  }
  return lc;
}

LoadResult failure(LoadStatus status, std::string message) {
  LoadResult result;
  result.status = status;
  result.message = std::move(message);
  return result;
}

/// Readers of the envelope's fields (version, generation, calibration): error text (empty when
/// fine) names the JSON path of the field.
class FieldReader {
 public:
  explicit FieldReader(std::string_view name) : name_(name) {}

  const json* member(const json& object, std::string_view key, std::string_view path) {
    if (!error_.empty()) return nullptr;
    if (!object.is_object()) {
      fail(path, "not an object");
      return nullptr;
    }
    const auto it = object.find(key);
    if (it == object.end()) {
      fail(fmt::format("{}.{}", path, key), "missing");
      return nullptr;
    }
    return &*it;
  }

  std::optional<std::int64_t> integer(const json& object, std::string_view key,
                                      std::string_view path) {
    const json* value = member(object, key, path);
    if (value == nullptr) return std::nullopt;
    if (value->is_number_unsigned()) {
      const auto u = value->get<std::uint64_t>();
      if (u > static_cast<std::uint64_t>(INT64_MAX)) {
        fail(fmt::format("{}.{}", path, key), "integer out of range");
        return std::nullopt;
      }
      return static_cast<std::int64_t>(u);
    }
    if (!value->is_number_integer()) {
      fail(fmt::format("{}.{}", path, key), "not an integer");
      return std::nullopt;
    }
    return value->get<std::int64_t>();
  }

  void fail(std::string_view path, std::string_view what) {
    if (error_.empty()) error_ = fmt::format("{}: {}: {}", name_, path, what);
  }
  [[nodiscard]] bool ok() const { return error_.empty(); }
  [[nodiscard]] std::string take_error() { return std::move(error_); }

 private:
  std::string_view name_;
  std::string error_;
};

}  // namespace

std::string_view to_string(LoadStatus status) noexcept {
  switch (status) {
    case LoadStatus::kLoaded:
      return "loaded";
    case LoadStatus::kMissing:
      return "missing";
    case LoadStatus::kCorrupt:
      return "corrupt";
    case LoadStatus::kWrongVersion:
      return "wrong version";
    case LoadStatus::kUnreadable:
      return "unreadable";
  }
  return "?";
}

std::string_view to_string(SaveStep step) noexcept {
  switch (step) {
    case SaveStep::kValidate:
      return "validate";
    case SaveStep::kCreate:
      return "create temporary file";
    case SaveStep::kWrite:
      return "write";
    case SaveStep::kFsync:
      return "fsync";
    case SaveStep::kClose:
      return "close";
    case SaveStep::kRename:
      return "rename";
    case SaveStep::kFsyncDirectory:
      return "fsync directory";
  }
  return "?";
}

std::string validate_calibration(const calib::Calibration& c) {
  const auto& e = c.electrical;
  for (const double v : {e.offset_sin, e.offset_cos, e.amplitude_sin, e.amplitude_cos, e.beta_rad,
                         c.zero_offset_deg}) {
    if (!std::isfinite(v)) return "non-finite electrical parameter or zero offset";
  }
  if (!(e.amplitude_sin > 0.0) || !(e.amplitude_cos > 0.0)) return "amplitude not positive";
  if (c.direction != 1 && c.direction != -1) return "direction not +1 or -1";
  if (static_cast<unsigned>(c.mechanical) >
      static_cast<unsigned>(calib::MechanicalCorrection::kTable))
    return "unknown mechanical correction kind";
  if (c.harmonics.count > calib::kMaxHarmonics) return "harmonic count too large";
  for (std::size_t i = 0; i < c.harmonics.count; ++i) {
    if (c.harmonics.order[i] < 1) return fmt::format("harmonic {}: order 0", i);
    if (!std::isfinite(c.harmonics.cos_coef[i]) || !std::isfinite(c.harmonics.sin_coef[i]))
      return fmt::format("harmonic {}: non-finite coefficient", i);
  }
  if (c.table.count > calib::kMaxTablePoints) return "table count too large";
  for (std::size_t i = 0; i < c.table.count; ++i) {
    const double m = c.table.measured_deg[i];
    if (!std::isfinite(m) || m < 0.0 || m >= 360.0)
      return fmt::format("table point {}: measured angle not in [0, 360)", i);
    if (i > 0 && !(m > c.table.measured_deg[i - 1]))
      return fmt::format("table point {}: measured angles not ascending", i);
    if (!std::isfinite(c.table.error_deg[i]))
      return fmt::format("table point {}: non-finite error", i);
  }
  return {};
}

std::string encode_calibration_file(const calib::Calibration& c, std::uint64_t generation) {
  json doc;
  doc["format"] = kStoreFormatName;
  doc["version"] = kStoreFormatVersion;
  doc["generation"] = generation;
  doc["calibration"] = calib::io::calibration_to_json(c);  // the layout PARAMS.json has

  std::string payload = doc.dump(2) + "\n";
  std::string file = payload;
  file += kTrailerPrefix;
  file += sha256_hex(payload);
  file += '\n';
  return file;
}

LoadResult decode_calibration_file(std::string_view bytes, std::string_view name) {
  if (bytes.empty()) return failure(LoadStatus::kCorrupt, fmt::format("{}: empty file", name));

  // The trailer is the last line: "sha256 " + 64 lower-case hex digits + "\n".
  const std::size_t trailer_length = kTrailerPrefix.size() + kDigestHexLength + 1;
  const auto truncated = [&] {
    const LineColumn lc = line_column(bytes, bytes.size());
    return failure(LoadStatus::kCorrupt,
                   fmt::format("{}:{}:{}: no checksum trailer at the end (truncated or not a "
                               "calibration file)",
                               name, lc.line, lc.column));
  };
  if (bytes.size() < trailer_length + 1 || bytes.back() != '\n') return truncated();
  const std::size_t trailer_start = bytes.size() - trailer_length;
  if (bytes[trailer_start - 1] != '\n') return truncated();
  const std::string_view trailer = bytes.substr(trailer_start, trailer_length - 1);
  const std::string_view payload = bytes.substr(0, trailer_start);
  const std::string_view stored_digest = trailer.substr(kTrailerPrefix.size());
  const bool hex_ok = std::all_of(stored_digest.begin(), stored_digest.end(), [](char ch) {
    return (ch >= '0' && ch <= '9') || (ch >= 'a' && ch <= 'f');
  });
  if (!trailer.starts_with(kTrailerPrefix) || !hex_ok) return truncated();
  const std::string computed = sha256_hex(payload);
  if (computed != stored_digest) {
    const LineColumn lc = line_column(bytes, trailer_start);
    return failure(LoadStatus::kCorrupt,
                   fmt::format("{}:{}:{}: checksum mismatch (stored sha256 {}, computed {}): the "
                               "file was changed or damaged",
                               name, lc.line, lc.column, stored_digest, computed));
  }

  json doc;
  try {
    doc = json::parse(payload);
  } catch (const json::exception& e) {
    // Only reachable for a file whose checksum was recomputed after a bad edit.
    std::size_t byte = 0;
    if (const auto* pe = dynamic_cast<const json::parse_error*>(&e)) byte = pe->byte;
    const LineColumn lc = line_column(payload, byte > 0 ? byte - 1 : 0);
    return failure(LoadStatus::kCorrupt,
                   fmt::format("{}:{}:{}: not valid JSON", name, lc.line, lc.column));
  }
  if (!doc.is_object() || !doc.contains("format") || doc["format"] != kStoreFormatName) {
    return failure(LoadStatus::kCorrupt,
                   fmt::format("{}:1:1: not a calibration file (\"format\" is not \"{}\")", name,
                               kStoreFormatName));
  }
  FieldReader r(name);
  const auto version = r.integer(doc, "version", "");
  if (!version) return failure(LoadStatus::kCorrupt, r.take_error());
  if (*version != kStoreFormatVersion) {
    return failure(LoadStatus::kWrongVersion,
                   fmt::format("{}: format version {}, this build reads version {} only", name,
                               *version, kStoreFormatVersion));
  }
  LoadResult result;
  result.status = LoadStatus::kLoaded;
  const auto generation = r.integer(doc, "generation", "");
  if (generation && *generation < 0) r.fail("generation", "negative");
  if (const json* c = r.member(doc, "calibration", ""); c != nullptr && r.ok()) {
    // The one Calibration JSON reader; the ranges are validate_calibration()'s, below.
    auto calibration = calib::io::read_calibration_json(
        *c, calib::io::JsonPath().key("calibration"), calib::io::kLenientJsonPolicy);
    if (!calibration)
      r.fail(calibration.error().path.dotted(), calibration.error().message);
    else
      result.stored.calibration = *calibration;
  }
  if (!r.ok()) return failure(LoadStatus::kCorrupt, r.take_error());
  result.stored.generation = static_cast<std::uint64_t>(*generation);
  if (std::string why = validate_calibration(result.stored.calibration); !why.empty())
    return failure(LoadStatus::kCorrupt, fmt::format("{}: calibration: {}", name, why));
  return result;
}

CalibrationStore::CalibrationStore(std::string path, FileSystem& fs)
    : path_(std::move(path)), fs_(&fs) {}

LoadResult CalibrationStore::load() {
  auto bytes = fs_->read_file(path_, kStoreMaxFileBytes);
  if (!bytes) {
    if (bytes.error() == std::errc::no_such_file_or_directory) {
      return failure(LoadStatus::kMissing,
                     fmt::format("{}: no stored calibration, using defaults", path_));
    }
    return failure(LoadStatus::kUnreadable,
                   fmt::format("{}: cannot read: {}", path_, bytes.error().message()));
  }
  LoadResult result = decode_calibration_file(*bytes, path_);
  if (result.status == LoadStatus::kLoaded) {
    generation_ = result.stored.generation;
    highest_attempted_ = std::max(highest_attempted_, generation_);
  }
  return result;
}

std::expected<std::uint64_t, SaveError> CalibrationStore::save(const calib::Calibration& c) {
  const auto fail = [&](SaveStep step, std::error_code ec, std::string_view why = {}) {
    return std::unexpected(SaveError{
        step, ec,
        fmt::format("{}: {}: {}", path_, to_string(step), why.empty() ? ec.message() : why)});
  };
  if (std::string why = validate_calibration(c); !why.empty())
    return fail(SaveStep::kValidate, std::make_error_code(std::errc::invalid_argument), why);

  const std::uint64_t generation = std::max(generation_, highest_attempted_) + 1;
  highest_attempted_ = generation;
  const std::string bytes = encode_calibration_file(c, generation);
  const std::string tmp = temporary_path();

  auto fd = fs_->create_truncate(tmp, kStoreFileMode);
  if (!fd) return fail(SaveStep::kCreate, fd.error());
  const auto abandon = [&](SaveStep step, std::error_code ec, std::string_view why = {}) {
    fs_->remove(tmp);  // best effort: a left-over PATH.tmp is never read and is overwritten
    return fail(step, ec, why);
  };

  std::size_t done = 0;
  while (done < bytes.size()) {
    auto n = fs_->write(*fd, std::span<const char>(bytes).subspan(done));
    if (!n || *n == 0) {
      fs_->close(*fd);
      if (!n) return abandon(SaveStep::kWrite, n.error());
      return abandon(SaveStep::kWrite, std::make_error_code(std::errc::no_space_on_device),
                     "write made no progress");
    }
    done += *n;
  }
  if (std::error_code ec = fs_->fsync(*fd)) {
    fs_->close(*fd);
    return abandon(SaveStep::kFsync, ec);
  }
  if (std::error_code ec = fs_->close(*fd)) return abandon(SaveStep::kClose, ec);
  if (std::error_code ec = fs_->rename(tmp, path_)) return abandon(SaveStep::kRename, ec);

  const std::filesystem::path parent = std::filesystem::path(path_).parent_path();
  const std::filesystem::path directory = parent.empty() ? std::filesystem::path(".") : parent;
  // The new file is in place from here on, whatever the directory fsync says.
  generation_ = generation;
  if (std::error_code ec = fs_->fsync_directory(directory.string()))
    return fail(SaveStep::kFsyncDirectory, ec);
  return generation;
}

}  // namespace agw::gateway::store
