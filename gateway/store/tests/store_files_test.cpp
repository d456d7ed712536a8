// CalibrationStore on real files: damaged files on disk, a directory in the file's place, no write
// permission (in a child process without root's override), and a writer killed mid-save.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <random>
#include <thread>

#include "gateway/store/calibration_store.hpp"
#include "gateway/store/tests/store_test_support.hpp"

namespace agw::gateway::store {
namespace {

using test::TempDir;

/// Runs `child` in a forked process that drops root's permission override (if any), like the
/// unprivileged service user, and returns its exit status: child()'s result, 10 when root could
/// not be dropped, -1 when the child did not exit normally (or fork/waitpid failed).
template <typename Child>
int exit_status_as_service_user(Child child) {
  const pid_t pid = ::fork();
  if (pid < 0) return -1;
  if (pid == 0) {
    if (::geteuid() == 0 && (::setgid(65534) != 0 || ::setuid(65534) != 0)) ::_exit(10);
    ::_exit(child());
  }
  int status = 0;
  if (::waitpid(pid, &status, 0) != pid || !WIFEXITED(status)) return -1;
  return WEXITSTATUS(status);
}

class StoreFiles : public ::testing::Test {
 protected:
  std::string path() const { return (dir_ / "calibration.json").string(); }
  std::string good_file() const { return encode_calibration_file(test::sample_calibration(), 9); }
  LoadResult load() {
    CalibrationStore store(path(), fs_);
    return store.load();
  }
  void expect_invalid_defaults(const LoadResult& r, LoadStatus status) {
    EXPECT_EQ(r.status, status) << r.message;
    EXPECT_TRUE(r.calibration_invalid());
    EXPECT_EQ(r.stored, StoredCalibration{});
    EXPECT_FALSE(r.stored.calibration.calibrated);
    EXPECT_TRUE(r.message.starts_with(path())) << r.message;
  }
  TempDir dir_;
  PosixFileSystem fs_;
};

TEST_F(StoreFiles, Missing) {
  const LoadResult r = load();
  EXPECT_EQ(r.status, LoadStatus::kMissing);
  EXPECT_FALSE(r.calibration_invalid());
  EXPECT_EQ(r.stored, StoredCalibration{});
}

TEST_F(StoreFiles, Good) {
  test::write_bytes(path(), good_file());
  const LoadResult r = load();
  ASSERT_EQ(r.status, LoadStatus::kLoaded) << r.message;
  EXPECT_EQ(r.stored.calibration, test::sample_calibration());
  EXPECT_EQ(r.stored.generation, 9u);
}

// A file as the store wrote it before its calibration writer moved to calib/io (committed as test
// data): it keeps loading, and the store still writes the same calibration byte for byte.
TEST(StoredFormat, AFileWrittenBeforeLoadsAndIsWrittenTheSameAgain) {
  const std::string path = AGW_SOURCE_DIR "/gateway/store/tests/data/calibration-v1.json";
  const std::string bytes = test::read_bytes(path);
  ASSERT_FALSE(bytes.empty()) << path;
  const LoadResult r = decode_calibration_file(bytes, path);
  ASSERT_EQ(r.status, LoadStatus::kLoaded) << r.message;
  EXPECT_EQ(r.stored.calibration, test::sample_calibration());
  EXPECT_EQ(r.stored.generation, 9u);
  EXPECT_EQ(encode_calibration_file(test::sample_calibration(), 9), bytes);
}

TEST_F(StoreFiles, Truncated) {
  const std::string f = good_file();
  test::write_bytes(path(), f.substr(0, f.size() / 2));
  expect_invalid_defaults(load(), LoadStatus::kCorrupt);
}

TEST_F(StoreFiles, FlippedByte) {
  std::string f = good_file();
  f[f.size() / 3] ^= 0x04;
  test::write_bytes(path(), f);
  const LoadResult r = load();
  expect_invalid_defaults(r, LoadStatus::kCorrupt);
  EXPECT_NE(r.message.find("checksum mismatch"), std::string::npos) << r.message;
}

TEST_F(StoreFiles, FutureVersion) {
  std::string payload = test::payload_of(good_file());
  payload.replace(payload.find("\"version\": 1"), 12, "\"version\": 7");
  test::write_bytes(path(), test::reseal(payload));
  expect_invalid_defaults(load(), LoadStatus::kWrongVersion);
}

TEST_F(StoreFiles, Empty) {
  test::write_bytes(path(), "");
  const LoadResult r = load();
  expect_invalid_defaults(r, LoadStatus::kCorrupt);
  EXPECT_NE(r.message.find("empty"), std::string::npos) << r.message;
}

TEST_F(StoreFiles, TooLarge) {
  test::write_bytes(path(), std::string(kStoreMaxFileBytes + 1, ' '));
  expect_invalid_defaults(load(), LoadStatus::kUnreadable);
}

TEST_F(StoreFiles, DirectoryInItsPlace) {
  std::filesystem::create_directory(path());
  expect_invalid_defaults(load(), LoadStatus::kUnreadable);
  // Saving cannot replace a directory: storage error, directory untouched, no temporary left.
  CalibrationStore store(path(), fs_);
  const auto r = store.save(test::sample_calibration());
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().step, SaveStep::kRename) << r.error().message;
  EXPECT_TRUE(std::filesystem::is_directory(path()));
  EXPECT_FALSE(std::filesystem::exists(store.temporary_path()));
}

TEST_F(StoreFiles, StaleTemporaryFileIsIgnoredAndReplaced) {
  test::write_bytes(path(), good_file());
  test::write_bytes(path() + ".tmp", "half a file from a killed sav");
  const LoadResult r = load();
  ASSERT_EQ(r.status, LoadStatus::kLoaded) << r.message;
  CalibrationStore store(path(), fs_);
  ASSERT_EQ(store.load().status, LoadStatus::kLoaded);
  ASSERT_TRUE(store.save(test::sample_calibration(2.0)));
  EXPECT_FALSE(std::filesystem::exists(path() + ".tmp"));
  EXPECT_EQ(load().stored.generation, 10u);
}

TEST_F(StoreFiles, UnreadableFile) {
  // The child drops root's permission override (if any), like the unprivileged service user.
  test::write_bytes(path(), good_file());
  ::chmod(path().c_str(), 0200);
  ::chmod(dir_.path().c_str(), 0755);
  const int status = exit_status_as_service_user([&] {
    PosixFileSystem fs;
    CalibrationStore store(path(), fs);
    const LoadResult r = store.load();
    return r.status == LoadStatus::kUnreadable && r.calibration_invalid() ? 0 : 1;
  });
  EXPECT_EQ(status, 0) << "an unreadable file must load as kUnreadable";
}

TEST_F(StoreFiles, NoWritePermission) {
  test::write_bytes(path(), good_file());
  const std::string old_bytes = test::read_bytes(path());
  ::chmod(path().c_str(), 0644);
  ::chmod(dir_.path().c_str(), 0555);  // no new files (the temporary) in the directory
  const int status = exit_status_as_service_user([&] {
    PosixFileSystem fs;
    CalibrationStore store(path(), fs);
    if (store.load().status != LoadStatus::kLoaded) return 2;
    const auto r = store.save(test::sample_calibration(3.0));
    if (r) return 3;
    if (r.error().step != SaveStep::kCreate) return 4;
    if (r.error().code != std::errc::permission_denied) return 5;
    return 0;
  });
  EXPECT_EQ(status, 0) << "exit code names the failed expectation (see test)";
  ::chmod(dir_.path().c_str(), 0755);
  EXPECT_EQ(test::read_bytes(path()), old_bytes);
  EXPECT_EQ(load().stored.calibration, test::sample_calibration());
}

TEST_F(StoreFiles, WriterKilledDuringSavesLeavesOldOrNew) {
  // A child saves in a tight loop (alternating two calibrations); it is SIGKILLed at a random
  // moment, 100 times. Each time the file must load as one of the two, never broken.
  const calib::Calibration a = test::sample_calibration(0.0);
  const calib::Calibration b = test::sample_calibration(1.0);
  {
    CalibrationStore store(path(), fs_);
    ASSERT_TRUE(store.save(a));
  }
  std::mt19937 rng(12345);
  std::uniform_int_distribution<int> delay_us(0, 3000);
  std::uint64_t last_generation = 1;
  for (int round = 0; round < 100; ++round) {
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      PosixFileSystem fs;
      CalibrationStore store(path(), fs);
      (void)store.load();
      for (std::uint64_t i = 0;; ++i)
        (void)store.save(i % 2 ? a : b);
    }
    std::this_thread::sleep_for(std::chrono::microseconds(delay_us(rng)));
    ::kill(pid, SIGKILL);
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    const LoadResult r = load();
    ASSERT_EQ(r.status, LoadStatus::kLoaded) << "round " << round << ": " << r.message;
    ASSERT_TRUE(r.stored.calibration == a || r.stored.calibration == b) << "round " << round;
    ASSERT_GE(r.stored.generation, last_generation) << "generation went backwards";
    last_generation = r.stored.generation;
  }
}

}  // namespace
}  // namespace agw::gateway::store
