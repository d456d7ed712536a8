// gateway/ctl/socket_link.hpp — the real Link: a CAN_RAW socket (gateway/can's CanSocket, kernel
// timestamps, receive filters), SIGINT/SIGTERM through gateway/loop's EventLoop (signalfd), and
// stdin lines.
//
// Contract:
//  - open() fails with kNoSocketCan / kMissing / kDown naming the interface and what to do; a
//    link that goes down or disappears later ends next()/send() with the same failures.
//  - Signals are handled only with handle_signals = true (blocked in the calling thread: open the
//    link before any other thread starts).
//  - coalesce > 0: when the socket queue ran empty, the next wait for frames starts at least
//    `coalesce` after the previous one, so a 1 kHz stream costs a few hundred wake-ups a second
//    instead of a thousand (frames wait in the kernel's queue meanwhile; their timestamps are the
//    kernel's). Signals may be seen up to `coalesce` late.
//  - stdin that epoll cannot watch (a regular file, /dev/null) is read as always ready.
#pragma once

#include <chrono>
#include <deque>
#include <expected>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "gateway/can/can_socket.hpp"
#include "gateway/ctl/link.hpp"
#include "gateway/loop/event_loop.hpp"

namespace agw::gateway::ctl {

struct SocketLinkOptions {
  std::vector<can::CanFilter> filters;  ///< receive only these (empty: everything)
  bool handle_signals = true;
  std::chrono::microseconds coalesce{0};
  int receive_buffer = 0;  ///< SO_RCVBUF bytes (SO_RCVBUFFORCE when permitted), 0 = default
};

class SocketLink final : public Link {
 public:
  [[nodiscard]] static std::expected<std::unique_ptr<SocketLink>, LinkFailure> open(
      std::string_view interface, const SocketLinkOptions& options);
  ~SocketLink() override;

  std::expected<void, LinkFailure> send(const protocol::CanFrame& frame) override;
  std::expected<Event, LinkFailure> next(SteadyTime deadline, bool want_input) override;
  [[nodiscard]] std::uint64_t kernel_drops() const noexcept override {
    return socket_.counters().rx_overflow;
  }

 private:
  SocketLink(can::CanSocket socket, std::unique_ptr<loop::EventLoop> loop,
             const SocketLinkOptions& options)
      : socket_(std::move(socket)), loop_(std::move(loop)), options_(options) {}
  [[nodiscard]] LinkFailure failure(std::error_code ec) const;
  std::expected<bool, LinkFailure> try_receive(Event& out);
  void watch_input(bool want);
  void read_input();

  can::CanSocket socket_;
  std::unique_ptr<loop::EventLoop> loop_;
  SocketLinkOptions options_;
  int pending_signal_ = 0;
  bool input_watched_ = false;
  bool input_enabled_ = false;
  loop::EntryId input_entry_;
  bool input_always_ready_ = false;
  bool input_ready_ = false;
  bool input_eof_ = false;
  bool input_end_reported_ = false;
  std::string input_buffer_;
  std::deque<std::string> input_lines_;
  SteadyTime last_empty_{};
};

}  // namespace agw::gateway::ctl
