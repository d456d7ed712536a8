// Secret parsing, key file checks (mode, owner, type, content) and the key function vectors.
#include "gateway/security/secret.hpp"

#include <gtest/gtest.h>
#include <stdlib.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "gateway/security/tests/security_test_support.hpp"

namespace agw::gateway::security {
namespace {

constexpr std::string_view kHex16 = "00112233445566778899aabbccddeeff";

TEST(ComputeKey, MatchesOpensslCli) {
  // Vectors from the openssl command line (an independent implementation), e.g.
  //   printf '\x12\x34\x56\x78' |
  //   openssl dgst -sha256 -mac HMAC -macopt hexkey:00112233445566778899aabbccddeeff
  // prints 8d49e5ce….
  EXPECT_EQ(compute_key(test::test_secret(), 0x12345678u), 0x8d49e5ceu);
  const auto s32 =
      parse_secret_hex("0f1e2d3c4b5a69788796a5b4c3d2e1f00f1e2d3c4b5a69788796a5b4c3d2e1f0", "k");
  ASSERT_TRUE(s32) << s32.error();
  EXPECT_EQ(compute_key(*s32, 0xdeadbeefu), 0x548aa4cfu);
  // Byte order matters: the byte-swapped seed gives another key.
  EXPECT_NE(compute_key(test::test_secret(), 0x78563412u), 0x8d49e5ceu);
}

TEST(ParseSecret, AcceptsHexWithOptionalNewline) {
  for (const std::string& text :
       {std::string(kHex16), std::string(kHex16) + "\n", std::string(kHex16) + "\r\n",
        std::string("00112233445566778899AABBCCDDEEFF")}) {
    const auto s = parse_secret_hex(text, "k");
    ASSERT_TRUE(s) << s.error();
    ASSERT_EQ(s->bytes().size(), 16u);
    EXPECT_EQ(s->bytes()[0], 0x00);
    EXPECT_EQ(s->bytes()[10], 0xaa);
    EXPECT_EQ(s->bytes()[15], 0xff);
  }
  EXPECT_TRUE(parse_secret_hex(std::string(128, 'a'), "k"));  // 64 bytes: the maximum
}

TEST(ParseSecret, RefusesBadContentWithoutShowingIt) {
  struct Case {
    std::string text, expected;
  };
  const Case cases[] = {
      {"", "empty"},
      {"\n", "empty"},
      {std::string(kHex16) + "0", "odd number"},
      {"00112233445566778899aabbccddeefZ", "k:1:32: not a hexadecimal digit"},
      {std::string(kHex16) + "\n\n", "not a hexadecimal digit"},
      {" " + std::string(kHex16), "k:1:1:"},
      {"0011223344556677", "8 bytes"},
      {std::string(130, 'a'), "65 bytes"},
  };
  for (const Case& c : cases) {
    const auto s = parse_secret_hex(c.text, "k");
    ASSERT_FALSE(s) << c.text;
    EXPECT_NE(s.error().find(c.expected), std::string::npos) << c.text << " → " << s.error();
    EXPECT_EQ(s.error().find("Z"), std::string::npos) << "message shows secret material";
  }
}

std::string fmt_mode(unsigned mode) {
  char text[8];
  std::snprintf(text, sizeof text, "%04o", mode);
  return text;
}

class KeyFile : public ::testing::Test {
 protected:
  KeyFile() {
    std::string pattern = (std::filesystem::temp_directory_path() / "agw-key-XXXXXX").string();
    EXPECT_NE(::mkdtemp(pattern.data()), nullptr);
    dir_ = pattern;
  }
  ~KeyFile() override { std::filesystem::remove_all(dir_); }
  std::string write(const std::string& content, unsigned mode) {
    const std::string path = (dir_ / "key").string();
    std::ofstream(path, std::ios::trunc) << content;
    EXPECT_EQ(::chmod(path.c_str(), mode), 0);
    return path;
  }
  std::filesystem::path dir_;
};

TEST_F(KeyFile, ServiceOnlyFileLoads) {
  for (const unsigned mode : {0600u, 0400u}) {
    const auto s = load_secret_file(write(std::string(kHex16) + "\n", mode));
    ASSERT_TRUE(s) << s.error();
    EXPECT_EQ(compute_key(*s, 0x12345678u), 0x8d49e5ceu);
  }
}

TEST_F(KeyFile, GroupOrOtherAccessIsRefused) {
  for (const unsigned mode : {0640u, 0604u, 0644u, 0620u, 0602u, 0610u, 0601u}) {
    const auto s = load_secret_file(write(std::string(kHex16), mode));
    ASSERT_FALSE(s) << std::oct << mode;
    EXPECT_NE(s.error().find(fmt_mode(mode)), std::string::npos) << s.error();
    EXPECT_NE(s.error().find("chmod 600"), std::string::npos) << s.error();
  }
}

TEST_F(KeyFile, MissingEmptyDirectoryRefused) {
  const auto missing = load_secret_file((dir_ / "nope").string());
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().find("No such file"), std::string::npos) << missing.error();

  const auto empty = load_secret_file(write("", 0600));
  ASSERT_FALSE(empty);
  EXPECT_NE(empty.error().find("empty"), std::string::npos) << empty.error();

  const auto newline_only = load_secret_file(write("\n", 0600));
  ASSERT_FALSE(newline_only);
  EXPECT_NE(newline_only.error().find("empty"), std::string::npos) << newline_only.error();

  std::filesystem::create_directory(dir_ / "d");
  ::chmod((dir_ / "d").c_str(), 0700);
  const auto directory = load_secret_file((dir_ / "d").string());
  ASSERT_FALSE(directory);
  EXPECT_NE(directory.error().find("not a regular file"), std::string::npos) << directory.error();
}

TEST_F(KeyFile, BadContentRefusedWithPath) {
  const std::string path = write("abc hex\n", 0600);
  const auto s = load_secret_file(path);
  ASSERT_FALSE(s);
  EXPECT_TRUE(s.error().starts_with(path + ":1:4:")) << s.error();
}

TEST_F(KeyFile, FileOfAnotherUserIsRefused) {
  // Needs root to give the file away (CI and the dev machines run as root).
  const std::string path = write(std::string(kHex16), 0600);
  ASSERT_EQ(::chown(path.c_str(), 12345, 12345), 0) << "chown needs root";
  const auto s = load_secret_file(path);
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().find("owned by uid 12345"), std::string::npos) << s.error();
}

}  // namespace
}  // namespace agw::gateway::security
