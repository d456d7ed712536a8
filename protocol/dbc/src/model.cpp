// Look-ups and helpers of the DBC model.
#include "protocol/dbc/model.hpp"

#include <algorithm>

namespace agw::protocol::dbc {

const Signal* Message::find_signal(std::string_view signal_name) const noexcept {
  const auto it = std::find_if(signals.begin(), signals.end(),
                               [&](const Signal& s) { return s.name == signal_name; });
  return it == signals.end() ? nullptr : &*it;
}

const Message* Database::find_message(std::string_view name) const noexcept {
  const auto it = std::find_if(messages.begin(), messages.end(),
                               [&](const Message& m) { return m.name == name; });
  return it == messages.end() ? nullptr : &*it;
}

const Message* Database::find_message(std::uint32_t id, bool extended) const noexcept {
  const auto it = std::find_if(messages.begin(), messages.end(), [&](const Message& m) {
    return m.id == id && m.extended == extended;
  });
  return it == messages.end() ? nullptr : &*it;
}

namespace {
void clear_message_locations(Message& message) noexcept {
  message.location = {};
  for (Signal& signal : message.signals)
    signal.location = {};
}
}  // namespace

void clear_locations(Database& database) noexcept {
  for (Message& message : database.messages)
    clear_message_locations(message);
  if (database.independent_signals) clear_message_locations(*database.independent_signals);
}

bool same_content(const Database& a, const Database& b) {
  Database a_copy = a;
  Database b_copy = b;
  clear_locations(a_copy);
  clear_locations(b_copy);
  return a_copy == b_copy;
}

}  // namespace agw::protocol::dbc
