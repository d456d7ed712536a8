// CalibrationStore: format round trip, every save step failing (through the fault-injecting file
// system) leaves the previous file byte-for-byte intact and loadable, decoder robustness.
#include "gateway/store/calibration_store.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>

#include "gateway/store/tests/store_test_support.hpp"

namespace agw::gateway::store {
namespace {

using test::FaultInjectingFileSystem;
using test::FaultStep;
using test::TempDir;

TEST(CalibrationFile, RoundTripIsExact) {
  const calib::Calibration c = test::sample_calibration();
  const std::string file = encode_calibration_file(c, 42);
  const LoadResult r = decode_calibration_file(file, "x");
  ASSERT_EQ(r.status, LoadStatus::kLoaded) << r.message;
  EXPECT_EQ(r.stored.generation, 42u);
  EXPECT_EQ(r.stored.calibration, c);  // exact: JSON numbers are written round-trip exact
  EXPECT_FALSE(r.calibration_invalid());
}

TEST(CalibrationFile, DefaultsRoundTrip) {
  const LoadResult r = decode_calibration_file(encode_calibration_file({}, 0), "x");
  ASSERT_EQ(r.status, LoadStatus::kLoaded) << r.message;
  EXPECT_EQ(r.stored.calibration, calib::Calibration{});
}

TEST(CalibrationFile, IsHumanReadableJsonWithTrailer) {
  const std::string file = encode_calibration_file(test::sample_calibration(), 7);
  EXPECT_TRUE(file.starts_with("{\n  \"format\": \"agw-calibration\",\n  \"version\": 1,\n"))
      << file;
  EXPECT_NE(file.find("\"generation\": 7"), std::string::npos);
  EXPECT_NE(file.find("\"mechanical\": \"harmonic\""), std::string::npos);
  const std::string payload = test::payload_of(file);
  EXPECT_EQ(file, payload + "sha256 " + test::sha256_hex(payload) + "\n");
}

TEST(CalibrationFile, EveryTruncationIsCorrupt) {
  const std::string file = encode_calibration_file(test::sample_calibration(), 3);
  for (std::size_t n = 0; n < file.size(); ++n) {
    const LoadResult r = decode_calibration_file(std::string_view(file).substr(0, n), "f");
    ASSERT_EQ(r.status, LoadStatus::kCorrupt) << "prefix of " << n << " bytes";
    ASSERT_TRUE(r.calibration_invalid());
    ASSERT_EQ(r.stored, StoredCalibration{}) << "defaults expected";
    ASSERT_TRUE(r.message.starts_with("f")) << r.message;
  }
}

TEST(CalibrationFile, EveryFlippedByteIsCorrupt) {
  const std::string file = encode_calibration_file(test::sample_calibration(), 3);
  for (std::size_t i = 0; i < file.size(); ++i) {
    for (const unsigned char mask : {0x01, 0x20, 0x80}) {
      std::string bad = file;
      bad[i] = static_cast<char>(static_cast<unsigned char>(bad[i]) ^ mask);
      const LoadResult r = decode_calibration_file(bad, "f");
      ASSERT_EQ(r.status, LoadStatus::kCorrupt) << "byte " << i << " mask " << int(mask);
    }
  }
}

TEST(CalibrationFile, ChecksumMismatchMessageHasPosition) {
  std::string file = encode_calibration_file(test::sample_calibration(), 3);
  file[10] = 'X';
  const LoadResult r = decode_calibration_file(file, "/var/lib/agw/cal.json");
  EXPECT_EQ(r.status, LoadStatus::kCorrupt);
  EXPECT_TRUE(r.message.starts_with("/var/lib/agw/cal.json:")) << r.message;
  EXPECT_NE(r.message.find("checksum mismatch"), std::string::npos) << r.message;
}

TEST(CalibrationFile, FutureVersionIsWrongVersion) {
  const std::string file = encode_calibration_file(test::sample_calibration(), 3);
  std::string payload = test::payload_of(file);
  const auto at = payload.find("\"version\": 1");
  ASSERT_NE(at, std::string::npos);
  payload.replace(at, 12, "\"version\": 2");
  const LoadResult r = decode_calibration_file(test::reseal(payload), "f");
  EXPECT_EQ(r.status, LoadStatus::kWrongVersion);
  EXPECT_TRUE(r.calibration_invalid());
  EXPECT_NE(r.message.find("version 2"), std::string::npos) << r.message;
  EXPECT_EQ(r.stored, StoredCalibration{});
}

TEST(CalibrationFile, SealedButBrokenJsonNamesLineAndColumn) {
  const LoadResult r = decode_calibration_file(test::reseal("{\n  \"format\": ,\n}\n"), "f");
  EXPECT_EQ(r.status, LoadStatus::kCorrupt);
  EXPECT_TRUE(r.message.starts_with("f:2:")) << r.message;
}

TEST(CalibrationFile, SealedForeignJsonIsCorrupt) {
  const LoadResult r = decode_calibration_file(test::reseal("{\"hello\": 1}\n"), "f");
  EXPECT_EQ(r.status, LoadStatus::kCorrupt);
  EXPECT_NE(r.message.find("not a calibration file"), std::string::npos) << r.message;
}

TEST(CalibrationFile, SealedFieldErrorsNameTheField) {
  const std::string good = test::payload_of(encode_calibration_file(test::sample_calibration(), 3));
  struct Case {
    std::string from, to, field;
  };
  const Case cases[] = {
      {"\"direction\": -1", "\"direction\": 0", "calibration.direction"},
      {"\"direction\": -1", "\"direction\": \"cw\"", "calibration.direction"},
      {"\"mechanical\": \"harmonic\"", "\"mechanical\": \"lut\"", "calibration.mechanical"},
      {"\"calibrated\": true", "\"calibrated\": 1", "calibration.calibrated"},
      {"\"offset_sin_v\"", "\"offset_sine\"", "calibration.electrical.offset_sin_v"},
      {"\"order\": 4", "\"order\": 0", "calibration.harmonics[2].order"},
      {"\"generation\": 3", "\"generation\": -3", "generation"},
      {"\"measured_deg\": 120.5", "\"measured_deg\": 400.0", "table point 1"},
      {"\"amplitude_cos_v\": 1.9256789012", "\"amplitude_cos_v\": 0.0", "amplitude"},
  };
  for (const Case& c : cases) {
    std::string payload = good;
    const auto at = payload.find(c.from);
    ASSERT_NE(at, std::string::npos) << c.from;
    payload.replace(at, c.from.size(), c.to);
    const LoadResult r = decode_calibration_file(test::reseal(payload), "f");
    EXPECT_EQ(r.status, LoadStatus::kCorrupt) << c.to;
    EXPECT_NE(r.message.find(c.field), std::string::npos) << c.to << " → " << r.message;
    EXPECT_EQ(r.stored, StoredCalibration{}) << c.to;
  }
}

TEST(CalibrationFile, GarbageNeverLoads) {
  // Deterministic pseudo-random garbage of many lengths, incl. a trailer-like tail.
  std::uint64_t x = 0x9E3779B97F4A7C15ull;
  for (int len = 0; len < 600; len += 7) {
    std::string g;
    for (int i = 0; i < len; ++i) {
      x ^= x << 13;
      x ^= x >> 7;
      x ^= x << 17;
      g += static_cast<char>(x & 0xFF);
    }
    EXPECT_NE(decode_calibration_file(g, "g").status, LoadStatus::kLoaded);
    EXPECT_NE(decode_calibration_file(g + "\nsha256 " + std::string(64, 'a') + "\n", "g").status,
              LoadStatus::kLoaded);
  }
}

TEST(CalibrationStore, SaveThenLoad) {
  TempDir dir;
  PosixFileSystem fs;
  CalibrationStore store((dir / "cal.json").string(), fs);
  EXPECT_EQ(store.load().status, LoadStatus::kMissing);
  EXPECT_EQ(store.generation(), 0u);
  const auto g1 = store.save(test::sample_calibration());
  ASSERT_TRUE(g1) << g1.error().message;
  EXPECT_EQ(*g1, 1u);
  const auto g2 = store.save(test::sample_calibration(1.0));
  ASSERT_TRUE(g2) << g2.error().message;
  EXPECT_EQ(*g2, 2u);
  EXPECT_FALSE(std::filesystem::exists(store.temporary_path()));

  CalibrationStore again((dir / "cal.json").string(), fs);
  const LoadResult r = again.load();
  ASSERT_EQ(r.status, LoadStatus::kLoaded) << r.message;
  EXPECT_EQ(r.stored.calibration, test::sample_calibration(1.0));
  EXPECT_EQ(r.stored.generation, 2u);
  EXPECT_EQ(again.generation(), 2u);
  EXPECT_EQ(*again.save(test::sample_calibration()), 3u);
}

TEST(CalibrationStore, RefusesToStoreWhatItCouldNotLoad) {
  TempDir dir;
  PosixFileSystem fs;
  CalibrationStore store((dir / "cal.json").string(), fs);
  calib::Calibration c = test::sample_calibration();
  c.electrical.beta_rad = std::numeric_limits<double>::quiet_NaN();
  const auto r = store.save(c);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().step, SaveStep::kValidate);
  EXPECT_FALSE(std::filesystem::exists((dir / "cal.json").string()));
  EXPECT_FALSE(std::filesystem::exists(store.temporary_path()));
  c = test::sample_calibration();
  c.direction = 0;
  EXPECT_FALSE(store.save(c));
}

struct StepCase {
  FaultStep fault;
  SaveStep expected_step;
  int err;
};

void PrintTo(const StepCase& c, std::ostream* os) {
  *os << "step " << static_cast<int>(c.fault) << " errno " << c.err;
}

std::string step_case_name(const ::testing::TestParamInfo<StepCase>& info) {
  static constexpr const char* kNames[] = {
      "None",  "Create", "Write",  "ShortWriteThenEnospc", "ZeroWrite",
      "Fsync", "Close",  "Rename", "FsyncDirectory"};
  return std::string(kNames[static_cast<int>(info.param.fault)]) + "_errno" +
         std::to_string(info.param.err);
}

class SaveFailure : public ::testing::TestWithParam<StepCase> {};

TEST_P(SaveFailure, LeavesPreviousCalibrationIntactAndLoadable) {
  const StepCase p = GetParam();
  TempDir dir;
  FaultInjectingFileSystem fs;
  CalibrationStore store((dir / "cal.json").string(), fs);
  const calib::Calibration old_cal = test::sample_calibration();
  ASSERT_TRUE(store.save(old_cal));
  const std::string old_bytes = test::read_bytes((dir / "cal.json").string());

  fs.fail_step = p.fault;
  fs.fail_errno = p.err;
  fs.writes = 0;
  const auto r = store.save(test::sample_calibration(5.0));
  ASSERT_FALSE(r) << "the save must report the failure";
  EXPECT_EQ(r.error().step, p.expected_step) << r.error().message;
  EXPECT_TRUE(r.error().message.starts_with((dir / "cal.json").string())) << r.error().message;

  PosixFileSystem real;
  CalibrationStore reader((dir / "cal.json").string(), real);
  const LoadResult loaded = reader.load();
  ASSERT_EQ(loaded.status, LoadStatus::kLoaded) << loaded.message;
  if (p.expected_step == SaveStep::kFsyncDirectory) {
    // Renamed already: the new file is in place (durability unknown), and valid.
    EXPECT_EQ(loaded.stored.calibration, test::sample_calibration(5.0));
    EXPECT_EQ(store.generation(), 2u);
  } else {
    EXPECT_EQ(test::read_bytes((dir / "cal.json").string()), old_bytes) << "old file changed";
    EXPECT_EQ(loaded.stored.calibration, old_cal);
    EXPECT_EQ(store.generation(), 1u);
    EXPECT_FALSE(std::filesystem::exists(store.temporary_path())) << "temporary file left";
  }

  // The next save works and never reuses a generation number written before.
  fs.fail_step = FaultStep::kNone;
  const auto next = store.save(test::sample_calibration(6.0));
  ASSERT_TRUE(next) << next.error().message;
  EXPECT_EQ(*next, 3u);
  EXPECT_EQ(reader.load().stored.calibration, test::sample_calibration(6.0));
}

INSTANTIATE_TEST_SUITE_P(
    EveryStep, SaveFailure,
    ::testing::Values(StepCase{FaultStep::kCreate, SaveStep::kCreate, EACCES},
                      StepCase{FaultStep::kWrite, SaveStep::kWrite, EIO},
                      StepCase{FaultStep::kWrite, SaveStep::kWrite, ENOSPC},
                      StepCase{FaultStep::kShortWriteThenEnospc, SaveStep::kWrite, ENOSPC},
                      StepCase{FaultStep::kZeroWrite, SaveStep::kWrite, 0},
                      StepCase{FaultStep::kFsync, SaveStep::kFsync, EIO},
                      StepCase{FaultStep::kClose, SaveStep::kClose, EIO},
                      StepCase{FaultStep::kRename, SaveStep::kRename, EXDEV},
                      StepCase{FaultStep::kFsyncDirectory, SaveStep::kFsyncDirectory, EIO}),
    step_case_name);

TEST(CalibrationStore, FailedFirstSaveLeavesNoFile) {
  TempDir dir;
  FaultInjectingFileSystem fs;
  fs.fail_step = FaultStep::kFsync;
  CalibrationStore store((dir / "cal.json").string(), fs);
  EXPECT_FALSE(store.save(test::sample_calibration()));
  EXPECT_EQ(store.load().status, LoadStatus::kMissing);
  EXPECT_TRUE(std::filesystem::is_empty(dir.path()));
}

}  // namespace
}  // namespace agw::gateway::store
