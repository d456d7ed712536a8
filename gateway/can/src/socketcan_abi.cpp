// gateway/can/src/socketcan_abi.cpp — see socketcan_abi.hpp.
#include "gateway/can/socketcan_abi.hpp"

#include <linux/can/error.h>
#include <linux/errqueue.h>
#include <linux/time_types.h>
#include <sys/time.h>

#include <algorithm>
#include <cstring>

namespace agw::gateway::can {
namespace {

static_assert(protocol::kFdFlagBrs == CANFD_BRS);
static_assert(protocol::kFdFlagEsi == CANFD_ESI);
static_assert(protocol::kExtendedIdMask == CAN_EFF_MASK);
static_assert(protocol::kStandardIdMask == CAN_SFF_MASK);
static_assert(protocol::kFdMaxLen == CANFD_MAX_DLEN);
static_assert(offsetof(can_frame, data) == offsetof(canfd_frame, data));

// SO_TIMESTAMP* cmsg types as numbers: the libc macros pick old or new by time_t width, but a
// control message may carry either layout, so both are recognised.
constexpr int kTimestampOld = 29;     // SO_TIMESTAMP_OLD: struct timeval
constexpr int kTimestampNsOld = 35;   // SO_TIMESTAMPNS_OLD: struct timespec
constexpr int kTimestampingOld = 37;  // SO_TIMESTAMPING_OLD: struct timespec[3]
constexpr int kTimestampNew = 63;     // SO_TIMESTAMP_NEW: struct __kernel_sock_timeval
constexpr int kTimestampNsNew = 64;   // SO_TIMESTAMPNS_NEW: struct __kernel_timespec
constexpr int kTimestampingNew = 65;  // SO_TIMESTAMPING_NEW: struct __kernel_timespec[3]

KernelTime from_ns(std::int64_t sec, std::int64_t nsec) noexcept {
  return KernelTime{std::chrono::nanoseconds{sec * 1'000'000'000 + nsec}};
}

template <class T>
T load(const cmsghdr* c) noexcept {
  T v{};
  std::memcpy(&v, CMSG_DATA(c), sizeof v);  // cmsg data need not be aligned for T
  return v;
}

}  // namespace

can_filter to_kernel(const CanFilter& f) noexcept {
  can_filter k{};
  const std::uint32_t id_mask = f.extended ? CAN_EFF_MASK : CAN_SFF_MASK;
  k.can_id = (f.id & id_mask) | (f.extended ? CAN_EFF_FLAG : 0u) | (f.remote ? CAN_RTR_FLAG : 0u);
  // EFF and RTR in the mask: an 11-bit filter never matches a 29-bit frame with the same low
  // bits, and data filters never match remote frames.
  k.can_mask = (f.mask & id_mask) | CAN_EFF_FLAG | CAN_RTR_FLAG;
  if (f.inverted) k.can_id |= CAN_INV_FILTER;
  return k;
}

std::expected<canfd_frame, std::error_code> to_kernel(const protocol::CanFrame& frame) noexcept {
  canfd_frame out{};
  canid_t id = 0;
  if (frame.error) {
    id = CAN_ERR_FLAG | (frame.id & CAN_ERR_MASK);
  } else if (frame.extended) {
    if (frame.id > CAN_EFF_MASK) {
      return std::unexpected(make_error_code(CanErrc::kInvalidId));
    }
    id = frame.id | CAN_EFF_FLAG;
  } else {
    if (frame.id > CAN_SFF_MASK) {
      return std::unexpected(make_error_code(CanErrc::kInvalidId));
    }
    id = frame.id;
  }
  if (frame.fd) {
    if (frame.remote) {
      return std::unexpected(make_error_code(CanErrc::kRemoteFdFrame));
    }
    if (!protocol::is_valid_fd_length(frame.len)) {
      return std::unexpected(make_error_code(CanErrc::kInvalidLength));
    }
    out.can_id = id;
    out.len = frame.len;
    out.flags = frame.fd_flags & (CANFD_BRS | CANFD_ESI);
    std::copy_n(frame.data.begin(), frame.len, out.data);
    return out;
  }
  if (frame.len > CAN_MAX_DLEN) {
    return std::unexpected(make_error_code(CanErrc::kInvalidLength));
  }
  if (frame.remote) id |= CAN_RTR_FLAG;
  out.can_id = id;
  out.len = frame.len;  // can_frame::len (can_dlc) sits at the same offset
  if (!frame.remote) std::copy_n(frame.data.begin(), frame.len, out.data);
  return out;
}

std::expected<protocol::CanFrame, std::error_code> from_kernel(const void* data,
                                                               std::size_t nbytes) noexcept {
  if (nbytes != CAN_MTU && nbytes != CANFD_MTU) {
    return std::unexpected(make_error_code(CanErrc::kUnexpectedFrameSize));
  }
  canfd_frame k{};
  std::memcpy(&k, data, nbytes);
  protocol::CanFrame f;
  f.fd = nbytes == CANFD_MTU;
  if (f.fd ? !protocol::is_valid_fd_length(k.len) : k.len > CAN_MAX_DLEN) {
    return std::unexpected(make_error_code(CanErrc::kInvalidLength));
  }
  if ((k.can_id & CAN_ERR_FLAG) != 0) {
    f.error = true;
    f.id = k.can_id & CAN_ERR_MASK;
  } else if ((k.can_id & CAN_EFF_FLAG) != 0) {
    f.extended = true;
    f.id = k.can_id & CAN_EFF_MASK;
  } else {
    f.id = k.can_id & CAN_SFF_MASK;
  }
  f.remote = !f.fd && !f.error && (k.can_id & CAN_RTR_FLAG) != 0;
  f.len = k.len;
  if (f.fd) f.fd_flags = k.flags & (CANFD_BRS | CANFD_ESI);
  if (!f.remote) std::copy_n(k.data, k.len, f.data.begin());
  return f;
}

RxMetadata parse_control(const msghdr& msg) noexcept {
  RxMetadata out;
  out.control_truncated = (msg.msg_flags & MSG_CTRUNC) != 0;
  if (msg.msg_control == nullptr || msg.msg_controllen < sizeof(cmsghdr)) return out;
  auto* m = const_cast<msghdr*>(&msg);  // the CMSG macros take non-const pointers
  for (cmsghdr* c = CMSG_FIRSTHDR(m); c != nullptr; c = CMSG_NXTHDR(m, c)) {
    if (c->cmsg_level != SOL_SOCKET) continue;
    const std::size_t len = c->cmsg_len - CMSG_LEN(0);
    switch (c->cmsg_type) {
      case kTimestampOld:
        if (len >= sizeof(timeval)) {
          const auto tv = load<timeval>(c);
          out.time = from_ns(tv.tv_sec, static_cast<std::int64_t>(tv.tv_usec) * 1000);
          out.has_time = true;
        }
        break;
      case kTimestampNew:
        if (len >= sizeof(__kernel_sock_timeval)) {
          const auto tv = load<__kernel_sock_timeval>(c);
          out.time = from_ns(tv.tv_sec, tv.tv_usec * 1000);
          out.has_time = true;
        }
        break;
      case kTimestampNsOld:
        if (len >= sizeof(timespec)) {
          const auto ts = load<timespec>(c);
          out.time = from_ns(ts.tv_sec, ts.tv_nsec);
          out.has_time = true;
        }
        break;
      case kTimestampNsNew:
        if (len >= sizeof(__kernel_timespec)) {
          const auto ts = load<__kernel_timespec>(c);
          out.time = from_ns(ts.tv_sec, ts.tv_nsec);
          out.has_time = true;
        }
        break;
      case kTimestampingOld:
      case kTimestampingNew:
        // ts[0] is the software stamp; ts[2] the raw hardware one. Prefer software (same clock
        // as the other timestamp kinds); fall back to hardware when only that is filled in.
        if (len >= 3 * sizeof(__kernel_timespec)) {
          __kernel_timespec ts[3];
          std::memcpy(ts, CMSG_DATA(c), sizeof ts);
          const __kernel_timespec& pick = (ts[0].tv_sec != 0 || ts[0].tv_nsec != 0) ? ts[0] : ts[2];
          if (pick.tv_sec != 0 || pick.tv_nsec != 0) {
            out.time = from_ns(pick.tv_sec, pick.tv_nsec);
            out.has_time = true;
          }
        }
        break;
      case SO_RXQ_OVFL:
        if (len >= sizeof(std::uint32_t)) {
          out.drops = load<std::uint32_t>(c);
          out.has_drops = true;
        }
        break;
      default:
        break;
    }
  }
  return out;
}

}  // namespace agw::gateway::can
