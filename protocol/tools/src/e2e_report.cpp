// E2EReport: see e2e_report.hpp.
#include "protocol/tools/src/e2e_report.hpp"

#include <fmt/format.h>

#include "protocol/e2e_dbc.hpp"

namespace agw::protocol::tools {

E2EReport E2EReport::build(const dbc::Database& database, const DatabaseCodec& codec) {
  E2EReport report;
  for (const MessageCodec& m : codec.messages()) {
    auto bound = bind_e2e(database, m);
    if (!bound) {
      report.problems_.push_back(bound.error());
      continue;
    }
    if (!*bound) continue;
    report.messages_[{m.message().id, m.message().extended}] =
        Protected{std::string(display_name(m.message())), (*bound)->config};
  }
  return report;
}

const E2EReport::Protected* E2EReport::find(const CanFrame& frame) const noexcept {
  if (frame.remote || frame.error) return nullptr;
  const auto it = messages_.find({frame.id, frame.extended});
  return it == messages_.end() ? nullptr : &it->second;
}

std::optional<E2ECheckResult> E2EReport::check(const CandumpRecord& record) {
  const Protected* p = find(record.frame);
  if (p == nullptr) return std::nullopt;
  const Key key{std::string(record.interface), record.frame.id, record.frame.extended};
  auto it = receivers_.find(key);
  if (it == receivers_.end()) it = receivers_.emplace(key, E2EChecker(p->config)).first;
  return it->second.check(record.frame.payload());
}

std::string E2EReport::text(const CandumpRecord& record, const E2ECheckResult& r) const {
  const Protected* p = find(record.frame);
  const std::string head = fmt::format(" :: E2E P11 {}", to_string(r.status));
  switch (r.status) {
    case E2EStatus::kOk:
    case E2EStatus::kRepeated:
      return fmt::format("{} (counter {})", head, r.counter);
    case E2EStatus::kOkSomeLost:
      return fmt::format("{} (counter {}, {} lost)", head, r.counter, r.delta - 1);
    case E2EStatus::kWrongSequence:
      return fmt::format("{} (counter {}, delta {} > MaxDeltaCounter {})", head, r.counter, r.delta,
                         p ? p->config.max_delta_counter : 0);
    case E2EStatus::kNoNewData:
      return head;
    case E2EStatus::kError:
      break;
  }
  switch (r.error) {
    case E2EErrc::kWrongCrc:
      return fmt::format("{} wrong CRC (Crc 0x{:02X}, expected 0x{:02X})", head, r.received_crc,
                         r.computed_crc);
    case E2EErrc::kWrongLength:
      return fmt::format("{} wrong length ({} bytes, expected {})", head, record.frame.len,
                         p ? p->config.length_bytes() : 0);
    case E2EErrc::kWrongDataIdNibble:
      return fmt::format("{} wrong data-ID nibble (expected 0x{:X})", head,
                         p ? (p->config.data_id >> 8) & 0x0F : 0);
    default:
      return fmt::format("{} {}", head, to_string(r.error));
  }
}

void E2EReport::annotate(const CandumpRecord& record, std::string& line) {
  if (const auto r = check(record)) line += text(record, *r);
}

void E2EReport::annotate_json(const CandumpRecord& record, std::string& out) {
  const auto r = check(record);
  if (!r || out.empty() || out.back() != '}') return;
  out.pop_back();
  out += R"(,"e2e":)";
  out += json(*r).dump();
  out += '}';
}

nlohmann::ordered_json E2EReport::json(const E2ECheckResult& r) {
  nlohmann::ordered_json j;
  j["profile"] = "P11";
  j["status"] = std::string(to_string(r.status));
  if (r.status == E2EStatus::kError) {
    j["error"] = std::string(to_string(r.error));
    if (r.error != E2EErrc::kWrongLength) {
      j["counter"] = r.counter;
      j["crc"] = r.received_crc;
      j["expected_crc"] = r.computed_crc;
    }
    return j;
  }
  j["counter"] = r.counter;
  j["delta"] = r.delta;
  return j;
}

std::vector<std::string> E2EReport::summary() const {
  std::vector<std::string> lines;
  for (const auto& [key, rx] : receivers_) {
    const auto& [interface, id, extended] = key;
    const auto it = messages_.find({id, extended});
    const E2ECheckCounters& n = rx.counters();
    lines.push_back(fmt::format(
        "{}{}{}: {} frames: {} OK, {} OKSOMELOST ({} lost), {} REPEATED, {} WRONGSEQUENCE, "
        "{} ERROR ({} wrong CRC, {} wrong length, {} wrong data-ID nibble, {} counter 15)",
        interface, interface.empty() ? "" : " ", it == messages_.end() ? "?" : it->second.name,
        n.frames(), n.ok, n.ok_some_lost, n.lost_frames, n.repeated, n.wrong_sequence, n.errors(),
        n.wrong_crc, n.wrong_length, n.wrong_data_id_nibble, n.invalid_counter));
  }
  return lines;
}

std::expected<E2EEncoding, std::string> e2e_encoding(const dbc::Database& database,
                                                     const MessageCodec& message,
                                                     std::span<const SignalValue> given) {
  auto bound = bind_e2e(database, message);
  if (!bound) return std::unexpected(bound.error());
  if (!*bound)
    return std::unexpected(
        fmt::format("message '{}' is not E2E protected (E2EProfile)", message.message().name));
  E2EEncoding e{(*bound)->config, {(*bound)->crc, (*bound)->counter}};
  if ((*bound)->data_id_nibble) e.written.push_back(*(*bound)->data_id_nibble);
  for (const SignalValue& v : given) {
    for (const SignalHandle h : e.written) {
      if (v.handle == h)
        return std::unexpected(
            fmt::format("--e2e writes {}; leave it out", display_name(message.signal(h))));
    }
  }
  return e;
}

}  // namespace agw::protocol::tools
