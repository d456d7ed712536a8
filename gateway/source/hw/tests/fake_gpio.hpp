// Test support: a GpioChip that replays recorded edge sequences and records what is driven.
// Recorded sequences can be loaded from gpiomon's (libgpiod 1.6) default output format:
//   event:  RISING EDGE offset: 17 timestamp: [     123.000500000]
#pragma once

#include <sys/eventfd.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <deque>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "gateway/source/hw/gpio_lines.hpp"
#include "gateway/source/hw/hw_status.hpp"

namespace agw::gateway::source::hw::test {

enum class Requested { kNone, kInput, kEdges, kOutput };

struct FakeLineState {
  bool value = false;          ///< logical input value (what value() returns)
  std::deque<LineEdge> queue;  ///< edges waiting to be read
  Requested requested = Requested::kNone;
  LineRequest last_request{};
  std::vector<std::pair<std::int64_t, bool>> driven;  ///< (clock, value) of every set()
  std::vector<Requested> history;                     ///< every request, in order
  int efd = -1;
  bool fail_reads = false;
};

struct FakeGpio {
  std::map<unsigned, FakeLineState> lines;
  const std::int64_t* clock = nullptr;  ///< timestamps for `driven`
  bool fail_open = false;
  std::string name = "/dev/gpiochip-fake";

  FakeLineState& line(unsigned offset) { return lines[offset]; }

  /// Queues an edge (and updates the line's value, as the kernel would).
  void edge(unsigned offset, std::int64_t t_ns, bool rising) {
    auto& l = lines[offset];
    l.queue.push_back({t_ns, rising});
    l.value = rising;
    if (l.efd >= 0) {
      const std::uint64_t one = 1;
      (void)!::write(l.efd, &one, sizeof one);
    }
  }

  /// Loads gpiomon output; returns the number of edges queued.
  std::size_t load_gpiomon(const std::string& path) {
    std::ifstream f(path);
    if (!f) throw std::runtime_error("cannot open " + path);
    std::string text;
    std::size_t n = 0;
    while (std::getline(f, text)) {
      char kind[16] = {};
      unsigned offset = 0;
      long long sec = 0, nsec = 0;
      if (std::sscanf(text.c_str(), "event: %15s EDGE offset: %u timestamp: [ %lld.%9lld]", kind,
                      &offset, &sec, &nsec) != 4) {
        continue;  // comments, blank lines
      }
      const std::string k = kind;
      if (k != "RISING" && k != "FALLING") continue;
      edge(offset, sec * 1'000'000'000 + nsec, k == "RISING");
      ++n;
    }
    return n;
  }
};

class FakeEdges final : public EdgeEventSource {
 public:
  FakeEdges(FakeGpio& g, unsigned off) : g_(g), off_(off) {
    auto& l = g_.line(off_);
    l.efd = ::eventfd(l.queue.empty() ? 0 : 1, EFD_NONBLOCK | EFD_CLOEXEC);
  }
  ~FakeEdges() override {
    auto& l = g_.line(off_);
    ::close(l.efd);
    l.efd = -1;
    l.requested = Requested::kNone;
  }
  std::expected<bool, std::error_code> value() noexcept override { return g_.line(off_).value; }
  [[nodiscard]] int fd() const noexcept override { return g_.lines.at(off_).efd; }
  std::expected<std::size_t, std::error_code> read_events(
      std::span<LineEdge> out) noexcept override {
    auto& l = g_.line(off_);
    if (l.fail_reads) return std::unexpected(std::make_error_code(std::errc::io_error));
    std::size_t n = 0;
    while (n < out.size() && !l.queue.empty()) {
      out[n++] = l.queue.front();
      l.queue.pop_front();
    }
    std::uint64_t v = 0;
    if (l.queue.empty()) (void)!::read(l.efd, &v, sizeof v);
    return n;
  }

 private:
  FakeGpio& g_;
  unsigned off_;
};

class FakeInput final : public LineReader {
 public:
  FakeInput(FakeGpio& g, unsigned off) : g_(g), off_(off) {}
  ~FakeInput() override { g_.line(off_).requested = Requested::kNone; }
  std::expected<bool, std::error_code> value() noexcept override { return g_.line(off_).value; }

 private:
  FakeGpio& g_;
  unsigned off_;
};

class FakeOutput final : public LineOutput {
 public:
  FakeOutput(FakeGpio& g, unsigned off, bool initial) : g_(g), off_(off) { (void)set(initial); }
  ~FakeOutput() override { g_.line(off_).requested = Requested::kNone; }
  std::error_code set(bool v) noexcept override {
    g_.line(off_).driven.emplace_back(g_.clock != nullptr ? *g_.clock : 0, v);
    return {};
  }

 private:
  FakeGpio& g_;
  unsigned off_;
};

class FakeChip final : public GpioChip {
 public:
  explicit FakeChip(FakeGpio& g) : g_(g) {}
  [[nodiscard]] std::string_view name() const noexcept override { return g_.name; }
  std::expected<std::unique_ptr<LineReader>, SourceError> request_input(
      const LineRequest& r) override {
    if (auto busy = take(r, Requested::kInput)) return std::unexpected(std::move(*busy));
    return std::make_unique<FakeInput>(g_, r.offset);
  }
  std::expected<std::unique_ptr<EdgeEventSource>, SourceError> request_edges(
      const LineRequest& r) override {
    if (auto busy = take(r, Requested::kEdges)) return std::unexpected(std::move(*busy));
    return std::make_unique<FakeEdges>(g_, r.offset);
  }
  std::expected<std::unique_ptr<LineOutput>, SourceError> request_output(const LineRequest& r,
                                                                         bool initial) override {
    if (auto busy = take(r, Requested::kOutput)) return std::unexpected(std::move(*busy));
    return std::make_unique<FakeOutput>(g_, r.offset, initial);
  }

 private:
  /// Records the request; the error when the line is taken already.
  std::optional<SourceError> take(const LineRequest& r, Requested kind) {
    auto& l = g_.line(r.offset);
    if (l.requested != Requested::kNone) {  // uAPI v1: one request per line
      return SourceError{make_error_code(HwErrc::kGpioUnavailable),
                         "GPIO line " + std::to_string(r.offset) + " of fake chip busy"};
    }
    l.requested = kind;
    l.last_request = r;
    l.history.push_back(kind);
    return std::nullopt;
  }
  FakeGpio& g_;
};

/// An opener for HwSource that hands out a FakeChip over `g`.
inline auto fake_opener(FakeGpio& g) {
  return [&g](std::string_view chip) -> std::expected<std::unique_ptr<GpioChip>, SourceError> {
    if (g.fail_open) {
      return std::unexpected(SourceError{
          make_error_code(HwErrc::kGpioUnavailable),
          "GPIO chip " + std::string(chip) + " cannot be opened: No such file or directory"});
    }
    return std::make_unique<FakeChip>(g);
  };
}

}  // namespace agw::gateway::source::hw::test
