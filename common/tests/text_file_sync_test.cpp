// AtomicTextFile::commit() makes the new file durable: it fsyncs the file before the rename and
// the target's directory after it (without the latter a crash can lose the rename). This
// binary replaces fsync(2) by a recorder that calls the real system call, so it runs alone.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <vector>

#include "common/tests/temp_dir.hpp"
#include "common/text_file.hpp"

namespace {

struct Synced {
  ino_t inode;
  bool directory;
};
std::vector<Synced> g_synced;  // every fsync of this process, in order

}  // namespace

extern "C" int fsync(int fd) {
  struct stat st {};
  if (::fstat(fd, &st) == 0) g_synced.push_back({st.st_ino, S_ISDIR(st.st_mode)});
  return static_cast<int>(::syscall(SYS_fsync, fd));
}

namespace agw::common {
namespace {

ino_t inode_of(const std::filesystem::path& p) {
  struct stat st {};
  EXPECT_EQ(::stat(p.c_str(), &st), 0) << p;
  return st.st_ino;
}

TEST(AtomicTextFileSync, CommitSyncsTheFileThenItsDirectory) {
  test::TempDir dir;
  auto f = AtomicTextFile::create(dir / "out.txt");
  ASSERT_TRUE(f) << f.error().to_string();
  f->write("content\n");
  g_synced.clear();
  ASSERT_TRUE(f->commit());
  ASSERT_EQ(g_synced.size(), 2u);
  EXPECT_FALSE(g_synced[0].directory);
  EXPECT_EQ(g_synced[0].inode, inode_of(dir / "out.txt"));  // the file renamed into place
  EXPECT_TRUE(g_synced[1].directory);
  EXPECT_EQ(g_synced[1].inode, inode_of(dir.path()));
}

TEST(AtomicTextFileSync, ATargetWithoutDirectoryPartSyncsTheWorkingDirectory) {
  test::TempDir dir;
  const std::filesystem::path before = std::filesystem::current_path();
  std::filesystem::current_path(dir.path());
  auto f = AtomicTextFile::create("out.txt");
  ASSERT_TRUE(f) << f.error().to_string();
  g_synced.clear();
  const auto committed = f->commit();
  std::filesystem::current_path(before);
  ASSERT_TRUE(committed) << committed.error().to_string();
  ASSERT_EQ(g_synced.size(), 2u);
  EXPECT_TRUE(g_synced[1].directory);
  EXPECT_EQ(g_synced[1].inode, inode_of(dir.path()));
}

}  // namespace
}  // namespace agw::common
