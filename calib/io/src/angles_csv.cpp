// calib/io/src/angles_csv.cpp — ANGLES.csv writer and reader.
#include "calib/io/angles_csv.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "calib/io/src/csv_lines.hpp"

namespace agw::calib::io {
namespace {

constexpr std::array<std::string_view, 7> kColumns = {
    "t_s", "angle_deg", "position_deg", "turns", "velocity_dps", "radius", "flags"};

std::unexpected<IoError> error(IoErrc code, std::string_view source, std::size_t line,
                               std::size_t column, std::string message) {
  return std::unexpected(
      IoError{make_error_code(code), std::string(source), line, column, std::move(message)});
}

}  // namespace

std::expected<AnglesCsvWriter, IoError> AnglesCsvWriter::create(const std::filesystem::path& path) {
  auto file = common::AtomicTextFile::create(path);
  if (!file) return std::unexpected(to_io_error(std::move(file.error())));
  file->write(kAnglesHeader);
  file->write("\n");
  return AnglesCsvWriter(std::move(*file));
}

void AnglesCsvWriter::write(const calib::AngleOutput& o) {
  line_.clear();
  detail::append_number(line_, o.t_s);
  line_ += ',';
  detail::append_number(line_, o.angle_deg);
  line_ += ',';
  detail::append_number(line_, o.position_deg);
  line_ += ',';
  detail::append_number(line_, static_cast<std::int64_t>(o.turns));
  line_ += ',';
  detail::append_number(line_, o.velocity_dps);
  line_ += ',';
  detail::append_number(line_, o.radius);
  line_ += ',';
  detail::append_number(line_, static_cast<std::int64_t>(o.flags));
  line_ += '\n';
  file_.write(line_);
}

std::expected<void, IoError> AnglesCsvWriter::commit() {
  auto ok = file_.commit();
  if (!ok) return std::unexpected(to_io_error(std::move(ok.error())));
  return {};
}

std::expected<std::vector<calib::AngleOutput>, IoError> parse_angles_csv(std::string_view text,
                                                                         std::string_view source) {
  using detail::NumberStatus;
  detail::CsvLines lines(text);
  std::string_view line;
  if (!lines.next(line) || detail::blank_line(line))
    return error(IoErrc::kEmptyFile, source, 1, 1,
                 fmt::format("empty file: expected {}", kAnglesHeader));
  std::vector<detail::CsvField> fields;
  detail::split_fields(line, fields);
  const std::size_t width = fields.size();
  std::array<std::size_t, 7> col{};
  for (std::size_t k = 0; k < kColumns.size(); ++k) {
    const auto it = std::find_if(fields.begin(), fields.end(),
                                 [&](const detail::CsvField& f) { return f.text == kColumns[k]; });
    if (it == fields.end())
      return error(IoErrc::kMissingColumn, source, 1, 0,
                   fmt::format("missing column '{}' (required: {})", kColumns[k], kAnglesHeader));
    col[k] = static_cast<std::size_t>(it - fields.begin());
  }
  std::vector<calib::AngleOutput> rows;
  double previous_t = -std::numeric_limits<double>::infinity();
  while (lines.next(line)) {
    if (detail::blank_line(line)) continue;
    const std::size_t ln = lines.line_number();
    detail::split_fields(line, fields);
    if (fields.size() != width)
      return error(
          IoErrc::kFieldCount, source, ln, 0,
          fmt::format("expected {} fields as in the header, found {}", width, fields.size()));
    double v[7];
    for (std::size_t k = 0; k < 7; ++k) {
      const auto& f = fields[col[k]];
      const auto st = detail::parse_double(f.text, v[k]);
      if (st != NumberStatus::kOk)
        return error(st == NumberStatus::kNotFinite ? IoErrc::kNotFinite : IoErrc::kNotANumber,
                     source, ln, f.column,
                     fmt::format("column {}: '{}' is not a finite number", kColumns[k], f.text));
      const bool integer_column = k == 3 || k == 6;
      if (integer_column && v[k] != std::floor(v[k]))
        return error(IoErrc::kNotANumber, source, ln, f.column,
                     fmt::format("column {}: '{}' is not an integer", kColumns[k], f.text));
      if ((k == 3 && std::abs(v[k]) > 2147483647.0) ||
          (k == 6 && (v[k] < 0 || v[k] > 4294967295.0)))
        return error(IoErrc::kOutOfRange, source, ln, f.column,
                     fmt::format("column {}: '{}' is out of range", kColumns[k], f.text));
    }
    if (!(v[0] > previous_t))
      return error(IoErrc::kTimeNotIncreasing, source, ln, fields[col[0]].column,
                   "t_s must increase strictly");
    previous_t = v[0];
    calib::AngleOutput o;
    o.t_s = v[0];
    o.angle_deg = v[1];
    o.position_deg = v[2];
    o.turns = static_cast<std::int32_t>(v[3]);
    o.velocity_dps = v[4];
    o.radius = v[5];
    o.flags = static_cast<std::uint32_t>(v[6]);
    rows.push_back(o);
  }
  if (rows.empty()) return error(IoErrc::kEmptyFile, source, 2, 0, "no data rows after the header");
  return rows;
}

std::expected<std::vector<calib::AngleOutput>, IoError> read_angles_csv(
    const std::filesystem::path& path) {
  auto text = common::read_text_file(path);
  if (!text) return std::unexpected(to_io_error(std::move(text.error())));
  return parse_angles_csv(*text, path.string());
}

}  // namespace agw::calib::io
