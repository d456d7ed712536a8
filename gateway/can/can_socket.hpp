// gateway/can/can_socket.hpp — the gateway's CAN_RAW socket: non-blocking send and receive of
// CanFrames with kernel timestamps, receive filters, error frames, CAN FD, drop counting, and
// survival of interface down/up/removal.
//
// Contract:
//  - open() creates socket(PF_CAN, SOCK_RAW|SOCK_NONBLOCK|SOCK_CLOEXEC, CAN_RAW), applies the
//    options and binds to the interface by name. Needs no privilege beyond what AF_CAN needs
//    (none for CAN_RAW on current kernels; CAP_NET_RAW only where a security module demands it).
//  - send() never blocks and never retries. Queue full (ENOBUFS from the qdisc, or EAGAIN with
//    a small send_buffer) → the frame is dropped, counted in tx_overflow and the TxOverflow
//    flag is raised until take_tx_overflow(). Policy: drop-newest. The gateway's frames are
//    cyclic, and the next cycle carries fresher data; POLLOUT is no cure for ENOBUFS (the
//    socket stays writable while the qdisc is full, so waiting for it would spin).
//  - receive() returns one frame per call (error frames too, with frame.error set, after
//    updating error_state()); call it until it returns false (no error) on every
//    EPOLLIN/EPOLLERR.
//  - Link loss is a state, not a failure: ENETDOWN → down (still bound: the kernel resumes
//    delivery by itself when the interface comes up); ENODEV/ENXIO → absent (the kernel unbound
//    the socket). refresh_link() re-reads the interface (index, IFF_UP; an RTM_GETLINK round
//    trip, which waits for the kernel's rtnl lock) and re-binds to a new index. on_link_event()
//    applies an up/down event of the bound interface as it is, without that round trip, and
//    calls refresh_link() for the rest (lost notifications, removal, a new index).
//    The fd never changes, so the event-loop registration stays valid; filters and the error
//    mask are re-applied on re-bind (the kernel drops them when the interface is removed).
//  - The per-frame path (send, receive) does no allocation and no locking.
#pragma once

#include <net/if.h>

#include <array>
#include <cstdint>
#include <expected>
#include <span>
#include <string_view>
#include <system_error>
#include <vector>

#include "gateway/can/can_error.hpp"
#include "gateway/can/interface_monitor.hpp"
#include "gateway/can/socketcan_abi.hpp"
#include "gateway/can/status.hpp"
#include "protocol/can_frame.hpp"

namespace agw::gateway::can {

struct CanSocketOptions {
  /// CAN_RAW_FILTER. Empty: the kernel default (every data frame).
  std::span<const CanFilter> filters{};
  /// true: no data frames at all (error frames only, if error_mask says so). Overrides filters.
  bool no_data_frames = false;
  /// CAN_RAW_ERR_FILTER: error classes to receive (ErrorClass bits); 0 = none.
  std::uint32_t error_mask = kAllErrorClasses;
  /// CAN_RAW_FD_FRAMES: send and receive CAN FD frames too.
  bool fd_frames = false;
  /// CAN_RAW_LOOPBACK (kernel default on): other sockets on this host (candump) see our frames.
  bool loopback = true;
  /// CAN_RAW_RECV_OWN_MSGS: receive our own frames (TX confirmation; tests).
  bool receive_own = false;
  /// SO_SNDBUF in bytes (the kernel doubles it, minimum ≈ 4.5 KiB ≈ 19 frames); 0 = default.
  /// A small buffer turns ENOBUFS into EAGAIN (lely-core uses 0); both count as kQueueFull.
  int send_buffer = 0;
  /// SO_RCVBUF in bytes; 0 = default (≈ 200 KiB).
  int receive_buffer = 0;
  /// SO_TIMESTAMPNS: kernel receive timestamps in RxMetadata.
  bool timestamps = true;
  /// false: open() fails with ENODEV when the interface does not exist. true: open() succeeds
  /// in LinkState::kAbsent and binds when the interface appears.
  bool allow_absent = false;
};

/// Monotonic counters (libcanard style; never reset while the socket lives).
struct CanCounters {
  std::uint64_t rx_frames = 0;        ///< data and remote frames received
  std::uint64_t rx_error_frames = 0;  ///< error frames received (by class: errors)
  std::uint64_t rx_overflow = 0;      ///< frames the kernel dropped for us (SO_RXQ_OVFL)
  std::uint64_t rx_invalid = 0;       ///< frames of unexpected size/length (discarded)
  std::uint64_t rx_errors = 0;        ///< recvmsg failures other than EAGAIN and link errors
  std::uint64_t rx_no_timestamp = 0;  ///< frames without a timestamp although enabled
  std::uint64_t tx_frames = 0;        ///< frames handed to the kernel
  std::uint64_t tx_batches = 0;       ///< sendmmsg calls (send_batch)
  std::uint64_t tx_calls = 0;         ///< send + sendmmsg system calls
  std::uint64_t rx_calls = 0;         ///< recvmsg system calls (also those that found nothing)
  std::uint64_t tx_overflow = 0;      ///< dropped: TX queue full (ENOBUFS / EAGAIN)
  std::uint64_t tx_link_down = 0;     ///< dropped: interface down or absent
  std::uint64_t tx_invalid = 0;       ///< refused: frame not expressible
  std::uint64_t tx_errors = 0;        ///< dropped: other send errors
  std::uint64_t link_down = 0;        ///< transitions into LinkState::kDown
  std::uint64_t link_absent = 0;      ///< transitions into LinkState::kAbsent
  std::uint64_t link_up = 0;          ///< transitions into LinkState::kUp (not counting open())
  std::uint64_t rebinds = 0;          ///< successful binds to a new ifindex after the first bind
  std::uint64_t rebind_failures = 0;  ///< bind() failures while re-binding
  /// RTM_GETLINK round trips (refresh_link()): each takes the kernel's rtnl lock, so the loop
  /// makes one only at open, for a lost notification, removal or a new index — not on up/down.
  std::uint64_t link_queries = 0;
  CanErrorCounters errors;  ///< error frames by class
};

class CanSocket {
 public:
  CanSocket() = default;  ///< closed
  /// See the file comment. Errors: CanErrc::kInvalidInterfaceName, errno from socket /
  /// setsockopt / bind (EAFNOSUPPORT: no CAN in the kernel; ENODEV: no such CAN interface, or
  /// not a CAN interface; ENOPROTOOPT: CAN FD unsupported).
  [[nodiscard]] static std::expected<CanSocket, std::error_code> open(
      std::string_view interface, const CanSocketOptions& options);
  ~CanSocket();
  CanSocket(CanSocket&& other) noexcept;
  CanSocket& operator=(CanSocket&& other) noexcept;
  CanSocket(const CanSocket&) = delete;
  CanSocket& operator=(const CanSocket&) = delete;

  [[nodiscard]] int fd() const noexcept { return fd_; }
  [[nodiscard]] bool is_open() const noexcept { return fd_ >= 0; }
  [[nodiscard]] std::string_view interface() const noexcept { return {name_.data()}; }
  /// The interface index bound to; 0 when absent.
  [[nodiscard]] int ifindex() const noexcept { return ifindex_; }
  [[nodiscard]] bool fd_frames() const noexcept { return fd_enabled_; }

  [[nodiscard]] LinkState link_state() const noexcept { return link_; }
  [[nodiscard]] CanErrorState error_state() const noexcept { return errors_.state(); }
  /// Error-state tracker (take_worst_state() for the Diagnostics frame).
  [[nodiscard]] CanErrorTracker& error_tracker() noexcept { return errors_; }
  [[nodiscard]] const CanCounters& counters() const noexcept;

  /// True if a frame was dropped for a full queue since the last call (Diagnostics.TxOverflow).
  [[nodiscard]] bool take_tx_overflow() noexcept;

  /// Sends one frame without blocking. The error says which SendResult and the errno (or
  /// CanErrc) behind it.
  std::expected<void, SendError> send(const protocol::CanFrame& frame) noexcept;
  /// Sends `frames` in order with one sendmmsg per up to kMaxBatch frames; results[i] (size ≥
  /// frames.size()) is send_result() of what send(frames[i]) would have returned, and the
  /// counters are the same. Frames after a refused one are still tried (one by one).
  void send_batch(std::span<const protocol::CanFrame> frames,
                  std::span<SendResult> results) noexcept;
  static constexpr std::size_t kMaxBatch = 8;

  /// Reads one frame into the caller's `frame` and `meta`. true: both are filled. false: nothing
  /// more to read. An error: one was consumed (ENETDOWN, ENODEV: link state updated; invalid frame
  /// discarded; …) — call again, more frames may follow.
  std::expected<bool, std::error_code> receive(protocol::CanFrame& frame,
                                               RxMetadata& meta) noexcept;

  /// Re-reads the interface by name: absent → LinkState::kAbsent; present with a different index
  /// than the socket is bound to → bind (counted in rebinds); then up/down from IFF_UP.
  /// Returns an error only for unexpected failures (the link state covers the rest).
  std::error_code refresh_link() noexcept;
  /// Feeds an InterfaceMonitor event that concerns this interface (by name or index) or is a
  /// resync: up/down of the bound index is taken from the event, the rest refreshes. Returns
  /// true if the link state changed.
  bool on_link_event(const LinkEvent& event) noexcept;

 private:
  std::error_code apply_receive_filters() noexcept;
  void set_link(LinkState s) noexcept;
  void note_sent() noexcept;
  SendError note_send_error(int e) noexcept;
  void note_drops(std::uint32_t kernel_count) noexcept;
  void close() noexcept;

  int fd_ = -1;
  int ifindex_ = 0;
  bool fd_enabled_ = false;
  bool timestamps_ = false;
  bool ever_bound_ = false;
  bool tx_overflow_flag_ = false;
  LinkState link_ = LinkState::kClosed;
  std::array<char, IFNAMSIZ> name_{};
  std::uint32_t last_kernel_drops_ = 0;
  // Receive filters, kept to re-apply on re-bind: the kernel forgets a socket's filter list
  // when its interface is unregistered (raw_notify: count = 0 → no data frames after bind).
  std::vector<can_filter> filters_;
  bool no_data_frames_ = false;
  std::uint32_t error_mask_ = 0;
  mutable CanCounters counters_;
  CanErrorTracker errors_;
  alignas(8) std::array<unsigned char, kControlBufferSize> control_{};
};

}  // namespace agw::gateway::can
