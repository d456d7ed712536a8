// calib/io/src/samples_csv.cpp — reader and writer of the samples CSV (see samples_csv.hpp).
#include "calib/io/samples_csv.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <optional>

#include "calib/io/src/csv_lines.hpp"

namespace agw::calib::io {
namespace {

using detail::CsvField;
using detail::NumberStatus;

constexpr std::size_t kNone = static_cast<std::size_t>(-1);

std::unexpected<IoError> error(IoErrc code, std::string_view source, std::size_t line,
                               std::size_t column, std::string message) {
  return std::unexpected(
      IoError{make_error_code(code), std::string(source), line, column, std::move(message)});
}

std::string number_problem(NumberStatus status, std::string_view column, std::string_view text) {
  switch (status) {
    case NumberStatus::kEmpty:
      return fmt::format("column {}: empty field, expected a number", column);
    case NumberStatus::kNotFinite:
      return fmt::format("column {}: '{}' is not a finite number (NaN and infinity are refused)",
                         column, text);
    default:
      return fmt::format("column {}: '{}' is not a number", column, text);
  }
}

}  // namespace

const std::vector<double>* SampleTable::column(std::string_view name) const noexcept {
  for (std::size_t k = 0; k < extra_names.size(); ++k)
    if (extra_names[k] == name) return &extra_values[k];
  return nullptr;
}

std::expected<SampleTable, IoError> parse_samples_csv(std::string_view text,
                                                      std::string_view source,
                                                      const SamplesReadOptions& options) {
  detail::CsvLines lines(text);
  std::string_view line;
  if (!lines.next(line) || detail::blank_line(line))
    return error(IoErrc::kEmptyFile, source, 1, 1,
                 "empty file: expected a header row with t_s,sin_p,sin_n,cos_p,cos_n,q0,q1");

  std::vector<CsvField> fields;
  detail::split_fields(line, fields);
  std::vector<std::string> names;
  for (const auto& f : fields) {
    const std::string name(f.text);
    if (std::find(names.begin(), names.end(), name) != names.end())
      return error(IoErrc::kDuplicateColumn, source, 1, f.column,
                   fmt::format("column '{}' appears twice in the header", name));
    names.push_back(name);
  }
  auto find = [&](std::string_view name) {
    const auto it = std::find(names.begin(), names.end(), name);
    return it == names.end() ? kNone : static_cast<std::size_t>(it - names.begin());
  };

  std::array<std::size_t, 7> required{};
  for (std::size_t k = 0; k < required.size(); ++k) {
    required[k] = find(kRequiredSampleColumns[k]);
    if (required[k] == kNone)
      return error(IoErrc::kMissingColumn, source, 1, 0,
                   fmt::format("missing column '{}' (required: t_s,sin_p,sin_n,cos_p,cos_n,q0,q1)",
                               kRequiredSampleColumns[k]));
  }
  const std::size_t count_col = find("quadrant_count");

  SampleTable table;
  table.has_quadrant_count = count_col != kNone;
  std::vector<std::size_t> extra_cols;
  if (options.all_columns) {
    for (std::size_t c = 0; c < names.size(); ++c) {
      if (c == count_col || std::find(required.begin(), required.end(), c) != required.end())
        continue;
      extra_cols.push_back(c);
    }
  }
  for (const auto& wanted : options.columns) {
    const std::size_t c = find(wanted);
    if (c == kNone)
      return error(IoErrc::kMissingColumn, source, 1, 0,
                   fmt::format("missing column '{}' (asked for as a reference column)", wanted));
    if (std::find(extra_cols.begin(), extra_cols.end(), c) == extra_cols.end())
      extra_cols.push_back(c);
  }
  for (const auto& wanted : options.optional_columns) {
    const std::size_t c = find(wanted);
    if (c != kNone && std::find(extra_cols.begin(), extra_cols.end(), c) == extra_cols.end())
      extra_cols.push_back(c);
  }
  for (const std::size_t c : extra_cols)
    table.extra_names.push_back(names[c]);
  table.extra_values.resize(extra_cols.size());

  table.samples.reserve(text.size() / 64);
  for (auto& v : table.extra_values)
    v.reserve(text.size() / 64);

  std::optional<double> previous_t;
  std::size_t previous_line = 0;
  while (lines.next(line)) {
    if (detail::blank_line(line)) continue;
    const std::size_t ln = lines.line_number();
    detail::split_fields(line, fields);
    if (fields.size() != names.size())
      return error(IoErrc::kFieldCount, source, ln,
                   fields.size() > names.size() ? fields[names.size()].column : line.size() + 1,
                   fmt::format("expected {} fields as in the header, found {}", names.size(),
                               fields.size()));
    double v[7];
    for (std::size_t k = 0; k < 7; ++k) {
      const CsvField& f = fields[required[k]];
      if (const auto st = detail::parse_double(f.text, v[k]); st != NumberStatus::kOk)
        return error(st == NumberStatus::kNotFinite ? IoErrc::kNotFinite : IoErrc::kNotANumber,
                     source, ln, f.column, number_problem(st, kRequiredSampleColumns[k], f.text));
    }
    if (previous_t && !(v[0] > *previous_t))
      return error(IoErrc::kTimeNotIncreasing, source, ln, fields[required[0]].column,
                   fmt::format("t_s {} is not greater than {} on line {}: time must increase "
                               "strictly",
                               fields[required[0]].text, *previous_t, previous_line));
    for (std::size_t k : {5u, 6u}) {
      if (v[k] != 0.0 && v[k] != 1.0)
        return error(IoErrc::kNotABit, source, ln, fields[required[k]].column,
                     fmt::format("column {}: '{}' must be 0 or 1", kRequiredSampleColumns[k],
                                 fields[required[k]].text));
    }
    calib::Sample s;
    s.t_s = v[0];
    s.sin_p = v[1];
    s.sin_n = v[2];
    s.cos_p = v[3];
    s.cos_n = v[4];
    s.q0 = v[5] == 1.0;
    s.q1 = v[6] == 1.0;
    if (table.has_quadrant_count) {
      const CsvField& f = fields[count_col];
      std::int64_t count = 0;
      if (detail::parse_int(f.text, count) != NumberStatus::kOk || count < -1024 || count > 1023)
        return error(
            IoErrc::kBadQuadrantCount, source, ln, f.column,
            fmt::format("column quadrant_count: '{}' must be an integer in [-1024, 1023]", f.text));
      s.has_quadrant_count = true;
      s.quadrant_count = static_cast<std::int32_t>(count);
    }
    for (std::size_t k = 0; k < extra_cols.size(); ++k) {
      const CsvField& f = fields[extra_cols[k]];
      double x = 0.0;
      if (const auto st = detail::parse_double(f.text, x); st != NumberStatus::kOk)
        return error(st == NumberStatus::kNotFinite ? IoErrc::kNotFinite : IoErrc::kNotANumber,
                     source, ln, f.column, number_problem(st, names[extra_cols[k]], f.text));
      table.extra_values[k].push_back(x);
    }
    table.samples.push_back(s);
    if (table.first_data_line == 0) table.first_data_line = ln;
    table.last_data_line = ln;
    previous_t = v[0];
    previous_line = ln;
  }
  if (table.samples.empty())
    return error(IoErrc::kEmptyFile, source, lines.line_number() + 1, 0,
                 "no data rows after the header");
  return table;
}

std::expected<SampleTable, IoError> read_samples_csv(const std::filesystem::path& path,
                                                     const SamplesReadOptions& options) {
  auto text = common::read_text_file(path);
  if (!text) return std::unexpected(to_io_error(std::move(text.error())));
  return parse_samples_csv(*text, path.string(), options);
}

// ---------------------------------------------------------------------------------------------

std::expected<SamplesCsvWriter, IoError> SamplesCsvWriter::create(const std::filesystem::path& path,
                                                                  SamplesCsvLayout layout) {
  auto file = common::AtomicTextFile::create(path);
  if (!file) return std::unexpected(to_io_error(std::move(file.error())));
  std::string header = "t_s,sin_p,sin_n,cos_p,cos_n,q0,q1";
  if (layout.quadrant_count) header += ",quadrant_count";
  for (const auto& name : layout.extra_columns)
    header += "," + name;
  header += "\n";
  file->write(header);
  return SamplesCsvWriter(std::move(*file), std::move(layout));
}

void SamplesCsvWriter::write(const calib::Sample& s, std::span<const double> extra) {
  line_.clear();
  for (const double v : {s.t_s, s.sin_p, s.sin_n, s.cos_p, s.cos_n}) {
    detail::append_number(line_, v);
    line_ += ',';
  }
  line_ += s.q0 ? '1' : '0';
  line_ += ',';
  line_ += s.q1 ? '1' : '0';
  if (layout_.quadrant_count) {
    line_ += ',';
    detail::append_number(line_, static_cast<std::int64_t>(s.quadrant_count));
  }
  for (std::size_t k = 0; k < layout_.extra_columns.size(); ++k) {
    line_ += ',';
    if (k < extra.size()) detail::append_number(line_, extra[k]);
  }
  line_ += '\n';
  file_.write(line_);
}

std::expected<void, IoError> SamplesCsvWriter::commit() {
  auto ok = file_.commit();
  if (!ok) return std::unexpected(to_io_error(std::move(ok.error())));
  return {};
}

std::expected<void, IoError> write_samples_csv(const std::filesystem::path& path,
                                               std::span<const calib::Sample> samples) {
  SamplesCsvLayout layout;
  layout.quadrant_count = !samples.empty() && samples.front().has_quadrant_count;
  auto writer = SamplesCsvWriter::create(path, std::move(layout));
  if (!writer) return std::unexpected(std::move(writer.error()));
  for (const auto& s : samples)
    writer->write(s);
  return writer->commit();
}

}  // namespace agw::calib::io
