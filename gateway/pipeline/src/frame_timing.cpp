// FrameTimingRecorder: see frame_timing.hpp.
#include "gateway/pipeline/frame_timing.hpp"

#include <fmt/format.h>

#include <iterator>
#include <string_view>

#include "common/clock.hpp"
#include "common/text_file.hpp"

namespace agw::gateway::pipeline {

FrameTimingRecorder::FrameTimingRecorder(std::size_t capacity)
    : storage_(std::make_unique_for_overwrite<std::byte[]>(capacity * sizeof(FrameTiming))),
      capacity_(capacity) {}

std::int64_t FrameTimingRecorder::now_ns() noexcept {
  if (calibration_.usable()) return calibration_.to_mono_ns(read_cycles());
  ++clock_reads_;
  return common::monotonic_ns();
}

const FrameTiming& FrameTimingRecorder::at(std::size_t i) const noexcept {
  const std::size_t first = total_ <= capacity_ ? 0 : static_cast<std::size_t>(total_ % capacity_);
  const std::size_t slot = (first + i) % capacity_;
  return *std::launder(
      reinterpret_cast<const FrameTiming*>(storage_.get() + slot * sizeof(FrameTiming)));
}

std::expected<void, common::FileError> FrameTimingRecorder::write_csv(
    const std::string& path) const {
  auto file = common::AtomicTextFile::create(path);
  if (!file) return std::unexpected(file.error());
  fmt::memory_buffer text;
  fmt::format_to(std::back_inserter(text),
                 "sequence,alive,result,sample_t_s,sample_mono_ns,send_mono_ns,send_real_ns,"
                 "deadline_mono_ns,tick_due_mono_ns,wake_mono_ns,skipped\n");
  constexpr std::size_t kChunk = 1 << 16;  // handed to the file when this full
  for (std::size_t i = 0; i < size(); ++i) {
    const FrameTiming& t = at(i);
    fmt::format_to(std::back_inserter(text), "{},{},{},{},{},{},{},{},{},{},{}\n", t.sequence,
                   t.alive, t.result, t.sample_t_s, t.sample_mono_ns, t.send_mono_ns,
                   t.send_real_ns, t.deadline_mono_ns, t.tick_due_mono_ns, t.wake_mono_ns,
                   t.skipped);
    if (text.size() >= kChunk) {
      file->write(std::string_view(text.data(), text.size()));
      text.clear();
    }
  }
  file->write(std::string_view(text.data(), text.size()));
  return file->commit();
}

}  // namespace agw::gateway::pipeline
