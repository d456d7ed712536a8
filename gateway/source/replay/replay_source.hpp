// gateway/source/replay/replay_source.hpp — the `replay:PATH` source: a samples CSV (the calib
// contract, calib/io/samples_csv.hpp) played back in real time, paced by its t_s.
//
// Contract (in addition to SampleSource's):
//  - start() reads and checks the whole file (errors: "file:line:col: message"); a loop needs
//    at least two samples.
//  - Row i is due at epoch + (t_s[i] − t_s[0]) / speed, the epoch being the now_ns of the first
//    read(). Delivered samples keep the file's t_s (plus loop · loop_length_s when looping), so
//    t_s stays strictly increasing across loops.
//  - loop: after the last row the file starts again; one loop lasts (t_last − t_first) plus the
//    last row interval.
//  - End of file without loop: on_end = kStop → read() returns SourceErrc::kEndOfStream from
//    then on (the daemon stops); on_end = kHold → read() delivers nothing more (the gateway
//    keeps running and reports SensorStale).
//  - No allocation or I/O in read() (the file is in memory).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "calib/types.hpp"
#include "gateway/source/sample_source.hpp"

namespace agw::gateway::source::replay {

enum class ReplayEnd : std::uint8_t { kStop, kHold };

struct ReplayOptions {
  std::string path;
  bool loop = false;
  ReplayEnd on_end = ReplayEnd::kStop;
  double speed = 1.0;  ///< playback speed factor (> 0)
};

class ReplaySource final : public source::SampleSource {
 public:
  explicit ReplaySource(ReplayOptions options);

  [[nodiscard]] std::string_view name() const noexcept override { return name_; }
  std::expected<void, SourceError> start() override;
  void stop() noexcept override;
  std::expected<std::size_t, std::error_code> read(std::span<calib::Sample> out,
                                                   std::int64_t now_ns) noexcept override;
  [[nodiscard]] source::SourceCounters counters() const noexcept override { return counters_; }
  [[nodiscard]] std::int64_t sample_time_ns(const calib::Sample& s) const noexcept override;

  [[nodiscard]] std::size_t rows() const noexcept { return samples_.size(); }
  [[nodiscard]] std::uint64_t loops() const noexcept { return loop_; }
  [[nodiscard]] bool at_end() const noexcept { return ended_; }

 private:
  ReplayOptions options_;
  std::string name_;
  std::vector<calib::Sample> samples_;
  bool started_ = false;
  double loop_length_s_ = 0.0;
  bool have_epoch_ = false;
  std::int64_t epoch_ns_ = 0;
  std::size_t next_ = 0;
  std::uint64_t loop_ = 0;
  bool ended_ = false;
  source::SourceCounters counters_{};
};

}  // namespace agw::gateway::source::replay
