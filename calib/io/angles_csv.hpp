// calib/io/angles_csv.hpp — ANGLES.csv, the output of `angle-calib apply` (a contract):
//   t_s,angle_deg,position_deg,turns,velocity_dps,radius,flags
// angle in [0, 360), position continuous multi-turn, flags the decimal bit mask of
// calib::health. Numbers in the shortest form that reads back exactly.
#pragma once

#include <expected>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "calib/io/error.hpp"
#include "calib/types.hpp"

#include "common/text_file.hpp"

namespace agw::calib::io {

inline constexpr std::string_view kAnglesHeader =
    "t_s,angle_deg,position_deg,turns,velocity_dps,radius,flags";

/// Streams rows into a file that appears only on commit().
class AnglesCsvWriter {
 public:
  [[nodiscard]] static std::expected<AnglesCsvWriter, IoError> create(
      const std::filesystem::path& path);
  void write(const calib::AngleOutput& out);
  [[nodiscard]] std::expected<void, IoError> commit();

 private:
  explicit AnglesCsvWriter(common::AtomicTextFile file) : file_(std::move(file)) {}
  common::AtomicTextFile file_;
  std::string line_;
};

/// Reads an ANGLES.csv back (columns by name, extra columns ignored; same refusals as the
/// samples reader: missing column, non-number, NaN/inf, t_s not increasing, wrong field
/// count; turns and flags must be integers). Only the seven columns are filled in.
[[nodiscard]] std::expected<std::vector<calib::AngleOutput>, IoError> read_angles_csv(
    const std::filesystem::path& path);
[[nodiscard]] std::expected<std::vector<calib::AngleOutput>, IoError> parse_angles_csv(
    std::string_view text, std::string_view source);

}  // namespace agw::calib::io
