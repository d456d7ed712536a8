// libFuzzer target: the candump line reader (protocol/candump.hpp). Every line of the input is
// read; a line that reads as a frame must survive write → read unchanged (the log format is
// what candump -L writes, so our writer's output must be readable by our reader).
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "protocol/candump.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace agw::protocol;
  std::string_view input(reinterpret_cast<const char*>(data), size);
  while (!input.empty()) {
    const std::size_t eol = input.find('\n');
    const std::string_view line = input.substr(0, eol);
    input = eol == std::string_view::npos ? std::string_view{} : input.substr(eol + 1);

    const auto parsed = parse_candump_line(line);
    if (!parsed) {
      // Errors point into the line (or just past its end) and say what was expected.
      if (parsed.error().column == 0 || parsed.error().expected.empty()) std::abort();
      if (parsed.error().column > line.size() + 1 &&
          parsed.error().code != CandumpErrc::kLineTooLong)
        std::abort();
      continue;
    }
    if (parsed->kind != CandumpLineKind::kFrame) continue;
    const CanFrame& frame = parsed->record.frame;
    if (frame.len > (frame.fd ? kFdMaxLen : kClassicMaxLen)) std::abort();
    const std::string written = format_candump_log(parsed->record);
    const auto again = parse_candump_line(written);
    if (!again || again->kind != CandumpLineKind::kFrame) std::abort();
    CanFrame expected = frame;
    CanFrame got = again->record.frame;
    if (!frame.remote) {  // remote frames keep no data
      if (got != expected) std::abort();
    } else if (got.id != expected.id || got.len != expected.len || !got.remote) {
      std::abort();
    }
  }
  return 0;
}
