// AtomicTextFile: the target appears complete on commit(), never half-written.
#include "calib/io/text_file.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include "temp_dir.hpp"

namespace agw::calib::io {
namespace {

using test::TempDir;

TEST(AtomicTextFile, ReplacesTheTargetOnlyOnCommit) {
  TempDir dir;
  dir.write("out.txt", "old\n");
  {
    auto f = AtomicTextFile::create(dir / "out.txt");
    ASSERT_TRUE(f) << f.error().to_string();
    f->write("new ");
    f->write("content\n");
    EXPECT_EQ(*read_text_file(dir / "out.txt"), "old\n");  // untouched until commit
    EXPECT_EQ(dir.entries(), 2u);                          // the temporary file
    ASSERT_TRUE(f->commit());
  }
  EXPECT_EQ(*read_text_file(dir / "out.txt"), "new content\n");
  EXPECT_EQ(dir.entries(), 1u);
  struct stat st {};
  ASSERT_EQ(::stat((dir / "out.txt").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0644u);
}

TEST(AtomicTextFile, WithoutCommitTheOldFileStaysAndTheTemporaryGoes) {
  TempDir dir;
  dir.write("out.txt", "old\n");
  {
    auto f = AtomicTextFile::create(dir / "out.txt");
    ASSERT_TRUE(f);
    f->write("half");
  }
  EXPECT_EQ(*read_text_file(dir / "out.txt"), "old\n");
  EXPECT_EQ(dir.entries(), 1u);
}

TEST(AtomicTextFile, MissingDirectoryIsAnErrorNamingTheTarget) {
  const auto f = AtomicTextFile::create("/nonexistent-agw-dir/out.txt");
  ASSERT_FALSE(f);
  EXPECT_TRUE(f.error().code == std::errc::no_such_file_or_directory) << f.error().code;
  EXPECT_TRUE(f.error().to_string().starts_with("/nonexistent-agw-dir/out.txt: "));
}

}  // namespace
}  // namespace agw::calib::io
