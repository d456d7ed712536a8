// read_text_file and AtomicTextFile: the whole file read exactly, the target written complete on
// commit() or not at all.
#include "common/text_file.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include "common/tests/temp_dir.hpp"

namespace agw::common {
namespace {

using test::TempDir;

TEST(ReadTextFile, ReadsTheBytesExactly) {
  TempDir dir;
  const std::string bytes = std::string("a\r\nb\0c\n", 7) + std::string(200'000, 'x');
  dir.write("in.txt", bytes);
  const auto text = read_text_file(dir / "in.txt");
  ASSERT_TRUE(text) << text.error().to_string();
  EXPECT_EQ(*text, bytes);
}

TEST(ReadTextFile, MissingFileNamesTheFileAndTheReason) {
  const auto text = read_text_file("/nonexistent-agw-dir/in.txt");
  ASSERT_FALSE(text);
  EXPECT_TRUE(text.error().code == std::errc::no_such_file_or_directory) << text.error().code;
  EXPECT_EQ(text.error().to_string(),
            "/nonexistent-agw-dir/in.txt: cannot open: No such file or directory");
}

TEST(ReadTextFile, RefusesAFileAboveTheLimit) {
  TempDir dir;
  dir.write("in.txt", "0123456789");
  EXPECT_EQ(*read_text_file(dir / "in.txt", 10), "0123456789");
  const auto text = read_text_file(dir / "in.txt", 9);
  ASSERT_FALSE(text);
  EXPECT_TRUE(text.error().code == std::errc::file_too_large) << text.error().code;
  EXPECT_EQ(text.error().message, "file of 10 bytes is larger than the limit of 9 bytes");
}

TEST(ReadTextFile, ADirectoryIsAReadError) {
  TempDir dir;
  const auto text = read_text_file(dir.path());
  ASSERT_FALSE(text);
  EXPECT_TRUE(text.error().code == std::errc::is_a_directory) << text.error().code;
}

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
}  // namespace agw::common
