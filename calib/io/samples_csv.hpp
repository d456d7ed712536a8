// calib/io/samples_csv.hpp — the samples CSV (a contract):
//   a header row; required columns t_s,sin_p,sin_n,cos_p,cos_n,q0,q1 (seconds, volts, 0/1) in
//   any order; optional quadrant_count (integer in [−1024, 1023]); any other column is ignored
//   unless asked for (a reference column such as shaft_deg). Blank lines are skipped.
// The reader refuses, with file:line:col and a message: an empty file or one without data
// rows, a missing or duplicated column, a row with the wrong number of fields, a field that is
// not a number, NaN or infinity, t_s not strictly increasing, q0/q1 other than 0/1, a bad
// quadrant_count. The writer prints the shortest decimal form that reads back exactly.
#pragma once

#include <cstddef>
#include <expected>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "calib/io/error.hpp"
#include "calib/types.hpp"

#include "common/text_file.hpp"

namespace agw::calib::io {

inline constexpr std::string_view kRequiredSampleColumns[] = {"t_s",   "sin_p", "sin_n", "cos_p",
                                                              "cos_n", "q0",    "q1"};

struct SamplesReadOptions {
  /// Extra columns to read as numbers (each must exist; NaN/inf refused), e.g. {"shaft_deg"}.
  std::vector<std::string> columns;
  /// Extra columns to read when present (absent: no error), e.g. a truth column for a report.
  std::vector<std::string> optional_columns;
  /// Read every column that is neither required nor quadrant_count as a number.
  bool all_columns = false;
};

struct SampleTable {
  std::vector<calib::Sample> samples;
  bool has_quadrant_count = false;
  std::vector<std::string> extra_names;           ///< in file order
  std::vector<std::vector<double>> extra_values;  ///< extra_values[k][row]
  std::size_t first_data_line = 0;                ///< file lines of the first and last sample
  std::size_t last_data_line = 0;

  /// The values of extra column `name`, or nullptr when it was not read.
  [[nodiscard]] const std::vector<double>* column(std::string_view name) const noexcept;
};

[[nodiscard]] std::expected<SampleTable, IoError> read_samples_csv(
    const std::filesystem::path& path, const SamplesReadOptions& options = {});

/// Same, from text in memory; `source` names it in errors.
[[nodiscard]] std::expected<SampleTable, IoError> parse_samples_csv(
    std::string_view text, std::string_view source, const SamplesReadOptions& options = {});

struct SamplesCsvLayout {
  bool quadrant_count = false;             ///< write the quadrant_count column
  std::vector<std::string> extra_columns;  ///< after the standard ones, e.g. truth columns
};

/// Streams samples into a file that appears only on commit() (complete or not at all).
class SamplesCsvWriter {
 public:
  [[nodiscard]] static std::expected<SamplesCsvWriter, IoError> create(
      const std::filesystem::path& path, SamplesCsvLayout layout);

  /// `extra` must have one value per layout.extra_columns entry (missing ones are written
  /// empty, surplus ones dropped).
  void write(const calib::Sample& sample, std::span<const double> extra = {});

  [[nodiscard]] std::expected<void, IoError> commit();

 private:
  SamplesCsvWriter(common::AtomicTextFile file, SamplesCsvLayout layout)
      : file_(std::move(file)), layout_(std::move(layout)) {}
  common::AtomicTextFile file_;
  SamplesCsvLayout layout_;
  std::string line_;
};

/// All samples at once (quadrant_count written when the first sample has one).
[[nodiscard]] std::expected<void, IoError> write_samples_csv(
    const std::filesystem::path& path, std::span<const calib::Sample> samples);

}  // namespace agw::calib::io
