// gateway/store/calibration_store.hpp — the persistent calibration (calib::Calibration, which
// holds the zero offset and direction too) in one versioned, checksummed file, replaced
// atomically. File format: gateway/store/DESIGN.md.
//
// Contract:
//  - load() never throws and never crashes on any file content: a missing file gives defaults
//    and kMissing; a corrupt, truncated, foreign or future-version file, or one that cannot be
//    read (permissions, a directory in its place), gives defaults, a status for which
//    calibration_invalid() is true, and a message "PATH[:LINE:COL]: what" for the caller's log.
//  - save() writes PATH.tmp in the same directory, fsyncs it, renames it over PATH and fsyncs the
//    directory. Any failure before the rename removes the temporary file and leaves PATH as it
//    was; a failure of the directory fsync is reported although the new file is in place (its
//    durability is unknown: after a crash PATH holds the old or the new calibration, both valid).
//  - A killed process leaves PATH old or new, never partial: PATH is only ever replaced by
//    rename(2) of a fully written and fsynced file.
//  - Each save writes generation() + 1 (never a number written before, even after failures);
//    generation() is that of the file last loaded or saved, 0 when none.
//  - Not thread-safe; one store object per file, used by one thread at a time.
#pragma once

#include <cstdint>
#include <expected>
#include <string>
#include <string_view>
#include <system_error>

#include "calib/types.hpp"
#include "gateway/store/file_system.hpp"

namespace agw::gateway::store {

inline constexpr std::uint32_t kStoreFormatVersion = 1;
inline constexpr std::string_view kStoreFormatName = "agw-calibration";
/// Larger files are refused unread (a full table and 16 harmonics need about 40 KiB).
inline constexpr std::size_t kStoreMaxFileBytes = 1u << 20;
/// Mode of a new store file: the calibration is not a secret, but only the service writes it.
inline constexpr unsigned kStoreFileMode = 0644;

enum class LoadStatus : std::uint8_t {
  kLoaded,        ///< valid file, calibration as stored
  kMissing,       ///< no file: defaults, NOT_CALIBRATED
  kCorrupt,       ///< checksum, truncation, syntax or field error: defaults
  kWrongVersion,  ///< valid checksum but another format version: defaults
  kUnreadable,    ///< cannot be read (permission, directory in its place, I/O error): defaults
};

[[nodiscard]] std::string_view to_string(LoadStatus status) noexcept;

struct StoredCalibration {
  calib::Calibration calibration{};
  std::uint64_t generation = 0;
  friend bool operator==(const StoredCalibration&, const StoredCalibration&) = default;
};

struct LoadResult {
  LoadStatus status = LoadStatus::kMissing;
  StoredCalibration stored{};  ///< defaults (generation 0) unless kLoaded
  std::string message;         ///< empty for kLoaded, otherwise one log line

  /// The Diagnostics CalibrationInvalid indication: a file exists but cannot be used.
  [[nodiscard]] bool calibration_invalid() const noexcept {
    return status != LoadStatus::kLoaded && status != LoadStatus::kMissing;
  }
};

/// The step of a save that failed.
enum class SaveStep : std::uint8_t {
  kValidate,        ///< the calibration itself cannot be stored (non-finite value, bad count)
  kCreate,          ///< creating PATH.tmp
  kWrite,           ///< writing it (incl. a write that makes no progress)
  kFsync,           ///< fsync of PATH.tmp
  kClose,           ///< close of PATH.tmp
  kRename,          ///< rename PATH.tmp → PATH
  kFsyncDirectory,  ///< fsync of the directory (new file in place, durability unknown)
};

[[nodiscard]] std::string_view to_string(SaveStep step) noexcept;

struct SaveError {
  SaveStep step = SaveStep::kValidate;
  std::error_code code;
  std::string message;  ///< "PATH: step: reason"
};

class CalibrationStore {
 public:
  /// `fs` must outlive the store.
  CalibrationStore(std::string path, FileSystem& fs);

  [[nodiscard]] LoadResult load();
  /// Returns the generation written.
  [[nodiscard]] std::expected<std::uint64_t, SaveError> save(const calib::Calibration& calibration);

  [[nodiscard]] std::uint64_t generation() const noexcept { return generation_; }
  [[nodiscard]] const std::string& path() const noexcept { return path_; }
  [[nodiscard]] std::string temporary_path() const { return path_ + ".tmp"; }

 private:
  std::string path_;
  FileSystem* fs_;
  std::uint64_t generation_ = 0;         ///< of the file last loaded or saved
  std::uint64_t highest_attempted_ = 0;  ///< highest generation ever written (even if failed)
};

/// The file format on its own (no I/O): the bytes save() writes, and their parser.
/// `name` is used in messages (usually the path).
[[nodiscard]] std::string encode_calibration_file(const calib::Calibration& calibration,
                                                  std::uint64_t generation);
[[nodiscard]] LoadResult decode_calibration_file(std::string_view bytes, std::string_view name);

/// Why a calibration cannot be stored, or empty when it can (finite values, counts within the
/// arrays, direction ±1, positive amplitudes, table ascending in [0, 360), orders ≥ 1).
[[nodiscard]] std::string validate_calibration(const calib::Calibration& calibration);

}  // namespace agw::gateway::store
