#include "gateway/source/hw/gpiod_chip.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <gpiod.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <charconv>
#include <cstring>

#include "gateway/source/hw/hw_status.hpp"

namespace agw::gateway::source::hw {
namespace {

std::error_code errno_code(int e) noexcept {
  return {e, std::system_category()};
}

struct ChipCloser {
  void operator()(gpiod_chip* c) const noexcept {
    if (c != nullptr) gpiod_chip_close(c);
  }
};
using ChipHandle = std::shared_ptr<gpiod_chip>;

int request_flags(const LineRequest& r) noexcept {
  int f = 0;
  if (r.active_low) f |= GPIOD_LINE_REQUEST_FLAG_ACTIVE_LOW;
  if (r.open_drain) f |= GPIOD_LINE_REQUEST_FLAG_OPEN_DRAIN;
  switch (r.bias) {
    case LineRequest::Bias::kAsIs:
      break;
    case LineRequest::Bias::kDisable:
      f |= GPIOD_LINE_REQUEST_FLAG_BIAS_DISABLE;
      break;
    case LineRequest::Bias::kPullUp:
      f |= GPIOD_LINE_REQUEST_FLAG_BIAS_PULL_UP;
      break;
    case LineRequest::Bias::kPullDown:
      f |= GPIOD_LINE_REQUEST_FLAG_BIAS_PULL_DOWN;
      break;
  }
  return f;
}

// A requested line; releases it when destroyed. Holds the chip so that the line object (owned
// by the chip in libgpiod) stays valid.
class GpiodLine {
 public:
  GpiodLine(ChipHandle chip, gpiod_line* line) noexcept : chip_(std::move(chip)), line_(line) {}
  ~GpiodLine() {
    if (line_ != nullptr) gpiod_line_release(line_);
  }
  GpiodLine(const GpiodLine&) = delete;
  GpiodLine& operator=(const GpiodLine&) = delete;

  std::expected<bool, std::error_code> get() noexcept {
    const int v = gpiod_line_get_value(line_);
    if (v < 0) return std::unexpected(errno_code(errno));
    return v != 0;
  }
  [[nodiscard]] gpiod_line* line() const noexcept { return line_; }

 private:
  ChipHandle chip_;
  gpiod_line* line_;
};

class GpiodInput final : public LineReader {
 public:
  explicit GpiodInput(ChipHandle chip, gpiod_line* l) noexcept : line_(std::move(chip), l) {}
  std::expected<bool, std::error_code> value() noexcept override { return line_.get(); }

 private:
  GpiodLine line_;
};

class GpiodEdges final : public EdgeEventSource {
 public:
  GpiodEdges(ChipHandle chip, gpiod_line* l, int fd) noexcept
      : line_(std::move(chip), l), fd_(fd) {}
  std::expected<bool, std::error_code> value() noexcept override { return line_.get(); }
  [[nodiscard]] int fd() const noexcept override { return fd_; }
  std::expected<std::size_t, std::error_code> read_events(
      std::span<LineEdge> out) noexcept override {
    std::array<gpiod_line_event, 16> ev{};  // the kernel's per-line queue depth (uAPI v1)
    std::size_t total = 0;
    while (total < out.size()) {
      const auto want = static_cast<unsigned>(std::min(ev.size(), out.size() - total));
      const int n = gpiod_line_event_read_fd_multiple(fd_, ev.data(), want);
      if (n < 0) {
        if (errno == EAGAIN || errno == EWOULDBLOCK) break;
        if (errno == EINTR) continue;
        if (total > 0) break;  // report what we have; the error comes back on the next call
        return std::unexpected(errno_code(errno));
      }
      if (n == 0) break;
      for (int i = 0; i < n; ++i) {
        out[total].t_ns =
            static_cast<std::int64_t>(ev[static_cast<std::size_t>(i)].ts.tv_sec) * 1'000'000'000 +
            ev[static_cast<std::size_t>(i)].ts.tv_nsec;
        out[total].rising =
            ev[static_cast<std::size_t>(i)].event_type == GPIOD_LINE_EVENT_RISING_EDGE;
        ++total;
      }
      if (static_cast<unsigned>(n) < want) break;
    }
    return total;
  }

 private:
  GpiodLine line_;
  int fd_;
};

class GpiodOutput final : public LineOutput {
 public:
  explicit GpiodOutput(ChipHandle chip, gpiod_line* l) noexcept : line_(std::move(chip), l) {}
  std::error_code set(bool value) noexcept override {
    if (gpiod_line_set_value(line_.line(), value ? 1 : 0) < 0) return errno_code(errno);
    return {};
  }

 private:
  GpiodLine line_;
};

class GpiodChip final : public GpioChip {
 public:
  GpiodChip(ChipHandle chip, std::string name) : chip_(std::move(chip)), name_(std::move(name)) {}

  [[nodiscard]] std::string_view name() const noexcept override { return name_; }

  std::expected<std::unique_ptr<LineReader>, SourceError> request_input(
      const LineRequest& req) override {
    auto line = get_line(req);
    if (!line) return std::unexpected(line.error());
    if (gpiod_line_request_input_flags(*line, req.consumer, request_flags(req)) < 0) {
      return fail(req, "as input", errno);
    }
    return std::make_unique<GpiodInput>(chip_, *line);
  }

  std::expected<std::unique_ptr<EdgeEventSource>, SourceError> request_edges(
      const LineRequest& req) override {
    auto line = get_line(req);
    if (!line) return std::unexpected(line.error());
    if (gpiod_line_request_both_edges_events_flags(*line, req.consumer, request_flags(req)) < 0) {
      return fail(req, "for edge events", errno);
    }
    const int fd = gpiod_line_event_get_fd(*line);
    const int fl = fd >= 0 ? ::fcntl(fd, F_GETFL) : -1;
    if (fl < 0 || ::fcntl(fd, F_SETFL, fl | O_NONBLOCK) < 0) {
      const int e = errno;
      gpiod_line_release(*line);
      return fail(req, "for non-blocking events", e);
    }
    return std::make_unique<GpiodEdges>(chip_, *line, fd);
  }

  std::expected<std::unique_ptr<LineOutput>, SourceError> request_output(const LineRequest& req,
                                                                         bool initial) override {
    auto line = get_line(req);
    if (!line) return std::unexpected(line.error());
    if (gpiod_line_request_output_flags(*line, req.consumer, request_flags(req), initial ? 1 : 0) <
        0) {
      return fail(req, "as output", errno);
    }
    return std::make_unique<GpiodOutput>(chip_, *line);
  }

 private:
  std::expected<gpiod_line*, SourceError> get_line(const LineRequest& req) {
    gpiod_line* line = gpiod_chip_get_line(chip_.get(), req.offset);
    if (line == nullptr) {
      const int e = errno;
      return std::unexpected(SourceError{
          make_error_code(HwErrc::kGpioUnavailable),
          fmt::format("GPIO line {} of {} does not exist ({} has {} lines): {}", req.offset, name_,
                      name_, gpiod_chip_num_lines(chip_.get()), std::strerror(e))});
    }
    return line;
  }

  std::unexpected<SourceError> fail(const LineRequest& req, std::string_view how, int e) {
    return std::unexpected(SourceError{
        make_error_code(HwErrc::kGpioUnavailable),
        fmt::format("GPIO line {} of {} cannot be requested {}: {}{}", req.offset, name_, how,
                    std::strerror(e),
                    e == EBUSY ? " (used by another process or driver: see gpioinfo)" : "")});
  }

  ChipHandle chip_;
  std::string name_;
};

bool all_digits(std::string_view s) noexcept {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
}

}  // namespace

std::expected<std::unique_ptr<GpioChip>, SourceError> open_gpiod_chip(std::string_view chip) {
  if (chip.empty()) {
    return std::unexpected(SourceError{make_error_code(HwErrc::kConfigInvalid),
                                       "GPIO chip not configured (empty name)"});
  }
  // Resolve to a path so the message names the device node the user must check.
  std::string path;
  if (chip.front() == '/') {
    path = std::string(chip);
  } else if (all_digits(chip)) {
    path = fmt::format("/dev/gpiochip{}", chip);
  } else {
    path = fmt::format("/dev/{}", chip);
  }
  errno = 0;
  gpiod_chip* raw = gpiod_chip_open(path.c_str());
  const int e = errno != 0 ? errno : ENODEV;  // the path's reason, not the label search's
  if (raw == nullptr && chip.front() != '/' && !all_digits(chip)) {
    raw = gpiod_chip_open_by_label(std::string(chip).c_str());  // a label, e.g. "pinctrl-bcm2711"
  }
  if (raw == nullptr) {
    return std::unexpected(SourceError{
        make_error_code(HwErrc::kGpioUnavailable),
        fmt::format("GPIO chip {} cannot be opened: {}{}", path, std::strerror(e),
                    e == ENOENT   ? " (no such GPIO chip; list them with gpiodetect)"
                    : e == EACCES ? " (permission: add the service user to the gpio group)"
                                  : "")});
  }
  ChipHandle handle(raw, ChipCloser{});
  std::string name = gpiod_chip_name(raw) != nullptr ? gpiod_chip_name(raw) : path;
  return std::make_unique<GpiodChip>(std::move(handle), fmt::format("/dev/{}", name));
}

}  // namespace agw::gateway::source::hw
