// Test support: a sysfs-like IIO device tree in a temporary directory, with the kernel's real
// attribute names, and a FIFO standing in for /dev/iio:deviceN. Records are packed here by hand
// (byte by byte), independently of the decoder under test.
#pragma once

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace agw::gateway::source::hw::test {

namespace fs = std::filesystem;

class TempDir {
 public:
  TempDir() {
    std::string tmpl = (fs::temp_directory_path() / "agw-hw-XXXXXX").string();
    if (::mkdtemp(tmpl.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
    path_ = tmpl;
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  [[nodiscard]] const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

inline void write_file(const fs::path& p, const std::string& content) {
  fs::create_directories(p.parent_path());
  std::ofstream f(p, std::ios::trunc);
  f << content;
  if (!f) throw std::runtime_error("cannot write " + p.string());
}

inline std::string read_file(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream ss;
  ss << f.rdbuf();
  std::string s = ss.str();
  while (!s.empty() && (s.back() == '\n' || s.back() == ' '))
    s.pop_back();
  return s;
}

/// Appends `bytes` bytes of v in the given order at `off` (the record grows as needed).
inline void put(std::vector<std::uint8_t>& rec, std::size_t off, std::uint64_t v, std::size_t bytes,
                bool big_endian) {
  if (rec.size() < off + bytes) rec.resize(off + bytes, 0);
  for (std::size_t i = 0; i < bytes; ++i) {
    const auto b = static_cast<std::uint8_t>(v >> (8 * i));
    rec[big_endian ? off + bytes - 1 - i : off + i] = b;
  }
}

/// A raw value as a driver stores it: two's complement in `bits`, shifted left by `shift`.
inline std::uint64_t stored(std::int64_t raw, unsigned bits, unsigned shift) {
  const std::uint64_t mask = bits >= 64 ? ~std::uint64_t{0} : (std::uint64_t{1} << bits) - 1;
  return (static_cast<std::uint64_t>(raw) & mask) << shift;
}

class IioTree {
 public:
  explicit IioTree(const TempDir& tmp, std::string dir = "iio:device0",
                   std::string name = "tmag-adc")
      : root_(tmp.path() / "sys/bus/iio/devices"),
        dev_(tmp.path() / "dev"),
        dir_(std::move(dir)),
        name_(std::move(name)) {
    fs::create_directories(root_);
    fs::create_directories(dev_);
    create();
  }
  ~IioTree() {
    if (writer_ >= 0) ::close(writer_);
  }
  IioTree(const IioTree&) = delete;
  IioTree& operator=(const IioTree&) = delete;

  /// (Re)creates the device directory with its basic attributes.
  void create() {
    write("name", name_);
    write("buffer/enable", "0");
    write("buffer/length", "128");
    write("buffer/watermark", "1");
    write("trigger/current_trigger", "");
    write("sampling_frequency", "100");
    write("current_timestamp_clock", "realtime");
  }

  void add_scan(const std::string& chan, int index, const std::string& type, bool enabled = false) {
    write("scan_elements/" + chan + "_en", enabled ? "1" : "0");
    write("scan_elements/" + chan + "_index", std::to_string(index));
    write("scan_elements/" + chan + "_type", type);
  }
  void add_timestamp(int index) { add_scan("in_timestamp", index, "le:s64/64>>0"); }

  void write(const std::string& rel, const std::string& content) {
    write_file(dir_path() / rel, content + "\n");
  }
  [[nodiscard]] std::string read(const std::string& rel) const {
    return read_file(dir_path() / rel);
  }
  void remove_attr(const std::string& rel) { fs::remove(dir_path() / rel); }

  /// A FIFO as /dev/iio:deviceN; the test holds a non-blocking writer end.
  void make_fifo() {
    const auto p = node_path();
    fs::remove(p);
    if (::mkfifo(p.c_str(), 0600) != 0) throw std::runtime_error("mkfifo failed");
    if (writer_ >= 0) ::close(writer_);
    writer_ = ::open(p.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
    if (writer_ < 0) throw std::runtime_error("open fifo failed");
  }
  void push(const std::vector<std::uint8_t>& bytes) {
    const ssize_t n = ::write(writer_, bytes.data(), bytes.size());
    if (n != static_cast<ssize_t>(bytes.size())) throw std::runtime_error("fifo write short");
  }
  /// Device unregistered: directory and node disappear.
  void remove() {
    if (writer_ >= 0) ::close(writer_);
    writer_ = -1;
    fs::remove_all(dir_path());
    fs::remove(node_path());
  }

  [[nodiscard]] std::string sysfs_root() const { return root_.string(); }
  [[nodiscard]] std::string dev_dir() const { return dev_.string(); }
  [[nodiscard]] fs::path dir_path() const { return root_ / dir_; }
  [[nodiscard]] fs::path node_path() const { return dev_ / dir_; }

 private:
  fs::path root_, dev_;
  std::string dir_, name_;
  int writer_ = -1;
};

}  // namespace agw::gateway::source::hw::test
