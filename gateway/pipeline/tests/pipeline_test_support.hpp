// Test support for the pipeline: the project's DBC, a recording CAN transmitter and a scripted
// sample source on an injected clock.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "gateway/pipeline/can_transmitter.hpp"
#include "gateway/pipeline/cyclic_frames.hpp"
#include "gateway/source/sample_source.hpp"
#include "protocol/codec.hpp"
#include "protocol/dbc/parser.hpp"

namespace agw::gateway::test {

inline std::string project_dbc_text() {
  const std::string path = std::string(AGW_SOURCE_DIR) + "/dbc/angle_gateway.dbc";
  std::ifstream in(path);
  if (!in) {
    ADD_FAILURE() << "cannot read " << path;
    return {};
  }
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

inline protocol::dbc::Database parse_dbc(const std::string& text,
                                         protocol::dbc::Mode mode = protocol::dbc::Mode::kStrict) {
  protocol::dbc::ParseOptions o;
  o.mode = mode;
  o.file_name = "test.dbc";
  auto r = protocol::dbc::parse(text, o);
  if (!r.ok()) {
    std::string all;
    for (const auto& d : r.diagnostics)
      all += protocol::dbc::format(d) + "\n";
    ADD_FAILURE() << "DBC does not parse:\n" << all;
    std::abort();
  }
  return std::move(*r.database);
}

inline pipeline::CyclicFrameEncoder project_encoder(pipeline::CyclicFrameOptions o = {}) {
  auto e = pipeline::CyclicFrameEncoder::create(parse_dbc(project_dbc_text()), o);
  if (!e) {
    ADD_FAILURE() << e.error();
    std::abort();
  }
  return std::move(*e);
}

/// Records every frame; the result of send() and the link indications are set by the test.
class RecordingTransmitter final : public pipeline::CanTransmitter {
 public:
  RecordingTransmitter() { frames.reserve(1 << 16); }
  std::vector<protocol::CanFrame> frames;  ///< frames accepted (result == sent)
  can::SendResult result = can::SendResult::kSent;
  bool overflow = false;
  can::CanErrorState state = can::CanErrorState::kErrorActive;
  std::size_t refused = 0;
  bool record = true;  ///< false: count only (allocation test)
  std::size_t count = 0;

  can::SendResult send(const protocol::CanFrame& f) noexcept override {
    if (result != can::SendResult::kSent) {
      ++refused;
      if (result == can::SendResult::kQueueFull) overflow = true;
      return result;
    }
    ++count;
    if (record && frames.size() < frames.capacity()) frames.push_back(f);
    return result;
  }
  void send_batch(std::span<const protocol::CanFrame> batch,
                  std::span<can::SendResult> results) noexcept override {
    ++batches;
    pipeline::CanTransmitter::send_batch(batch, results);
  }
  std::size_t batches = 0;  ///< send_batch calls
  bool take_tx_overflow() noexcept override { return std::exchange(overflow, false); }
  can::CanErrorState take_worst_error_state() noexcept override { return state; }

  [[nodiscard]] std::vector<protocol::CanFrame> with_id(std::uint32_t id) const {
    std::vector<protocol::CanFrame> out;
    for (const auto& f : frames)
      if (f.id == id) out.push_back(f);
    return out;
  }
};

/// An ideal sensor turning at `speed_dps` (samples every `period_s`), on the sample's t_s =
/// time since the first read; `stop_after_s` ends the stream (nothing more delivered).
class ScriptedSource final : public source::SampleSource {
 public:
  double speed_dps = 360.0;
  double period_s = 1e-4;
  double stop_after_s = 1e9;
  double amplitude_v = 1.98;
  bool fail_reads = false;

  [[nodiscard]] std::string_view name() const noexcept override { return "scripted"; }
  std::expected<void, source::SourceError> start() override { return {}; }
  void stop() noexcept override {}
  std::expected<std::size_t, std::error_code> read(std::span<calib::Sample> out,
                                                   std::int64_t now_ns) noexcept override {
    if (fail_reads) return std::unexpected(std::make_error_code(std::errc::io_error));
    if (!have_epoch_) {
      epoch_ns_ = now_ns;
      have_epoch_ = true;
    }
    std::size_t n = 0;
    while (n < out.size()) {
      const double t = static_cast<double>(next_) * period_s;
      if (t > stop_after_s) break;
      if (epoch_ns_ + static_cast<std::int64_t>(std::llround(t * 1e9)) > now_ns) break;
      out[n++] = make(t);
      ++next_;
    }
    counters_.samples += n;
    return n;
  }
  [[nodiscard]] source::SourceCounters counters() const noexcept override { return counters_; }
  [[nodiscard]] std::int64_t sample_time_ns(const calib::Sample& s) const noexcept override {
    return epoch_ns_ + static_cast<std::int64_t>(std::llround(s.t_s * 1e9));
  }

  /// The shaft (= field) angle at t, degrees.
  [[nodiscard]] double truth_deg(double t) const { return std::fmod(speed_dps * t, 360.0); }

 private:
  calib::Sample make(double t) const {
    const double theta = speed_dps * t * std::numbers::pi / 180.0;
    calib::Sample s;
    s.t_s = t;
    const double vcm = 1.65;
    const double sd = amplitude_v * std::sin(2 * theta), cd = amplitude_v * std::cos(2 * theta);
    s.sin_p = vcm + sd / 2;
    s.sin_n = vcm - sd / 2;
    s.cos_p = vcm + cd / 2;
    s.cos_n = vcm - cd / 2;
    s.q0 = std::sin(theta) < 0;
    s.q1 = std::cos(theta) < 0;
    return s;
  }
  bool have_epoch_ = false;
  std::int64_t epoch_ns_ = 0;
  std::uint64_t next_ = 0;
  source::SourceCounters counters_{};
};

/// Physical value of `signal` in a frame of `codec`'s message.
inline double decoded(const protocol::MessageCodec& codec, const protocol::CanFrame& f,
                      std::string_view signal) {
  const auto h = codec.find_signal(signal);
  EXPECT_TRUE(h.has_value()) << signal;
  if (!h) return std::nan("");
  const auto v = codec.decode_physical(*h, f.payload());
  EXPECT_TRUE(v.has_value()) << signal;
  return v.value_or(std::nan(""));
}

inline std::uint64_t decoded_raw(const protocol::MessageCodec& codec, const protocol::CanFrame& f,
                                 std::string_view signal) {
  const auto h = codec.find_signal(signal);
  EXPECT_TRUE(h.has_value()) << signal;
  if (!h) return ~0ull;
  return codec.decode_raw(*h, f.payload()).value_or(~0ull);
}

}  // namespace agw::gateway::test
