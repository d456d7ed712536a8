// agw_vcan_rx_stamps — the benchmark's second socket: receives frames of the given ids on a CAN
// interface with kernel receive timestamps (SO_TIMESTAMPNS, CLOCK_REALTIME) and writes them to a
// CSV at the end ("id,ts_ns,data"), with no I/O while receiving (a preallocated array,
// recvmmsg in batches). A Python or candump receiver costs ~1 ms of a UML guest's vCPU per frame
// and cannot keep up with 1 kHz there (vcan_tests/DESIGN.md).
//
//   agw_vcan_rx_stamps IFACE OUT.csv MAX_FRAMES ID_HEX...
// Stops on SIGINT/SIGTERM or after MAX_FRAMES; prints "ready" once bound (stdout) and a JSON
// summary at the end (frames, receive errors, socket drops from SO_RXQ_OVFL).
#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <signal.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

namespace {

volatile sig_atomic_t g_stop = 0;
void on_signal(int) {
  g_stop = 1;
}

struct Record {
  std::uint32_t id;
  std::uint8_t len;
  std::uint8_t data[8];
  std::int64_t ts_ns;
};

constexpr unsigned kBatch = 64;

}  // namespace

int main(int argc, char** argv) {
  if (argc < 5) {
    std::fprintf(stderr, "usage: %s IFACE OUT.csv MAX_FRAMES ID_HEX...\n", argv[0]);
    return 2;
  }
  const std::string out_path = argv[2];
  const auto max_frames = static_cast<std::size_t>(std::stoull(argv[3]));
  std::vector<can_filter> filters;
  for (int i = 4; i < argc; ++i)
    filters.push_back(
        {static_cast<canid_t>(std::stoul(argv[i], nullptr, 16)), CAN_SFF_MASK | CAN_EFF_FLAG});

  const int sock = ::socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
  if (sock < 0) {
    std::fprintf(stderr, "socket: %s\n", std::strerror(errno));
    return 2;
  }
  ::setsockopt(sock, SOL_CAN_RAW, CAN_RAW_FILTER, filters.data(),
               static_cast<socklen_t>(filters.size() * sizeof(can_filter)));
  const int on = 1;
  ::setsockopt(sock, SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof on);
  ::setsockopt(sock, SOL_SOCKET, SO_RXQ_OVFL, &on, sizeof on);
  const int rcvbuf = 4 << 20;
  ::setsockopt(sock, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf);
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = static_cast<int>(::if_nametoindex(argv[1]));
  if (addr.can_ifindex == 0 || ::bind(sock, reinterpret_cast<sockaddr*>(&addr), sizeof addr) < 0) {
    std::fprintf(stderr, "bind %s: %s\n", argv[1], std::strerror(errno));
    return 2;
  }
  struct sigaction sa {};
  sa.sa_handler = on_signal;  // no SA_RESTART: recvmmsg returns EINTR
  ::sigaction(SIGINT, &sa, nullptr);
  ::sigaction(SIGTERM, &sa, nullptr);

  std::vector<Record> records(max_frames);
  std::size_t n = 0;
  std::uint64_t errors = 0;
  std::uint32_t dropped = 0;
  can_frame frames[kBatch];
  iovec iov[kBatch];
  alignas(cmsghdr) char control[kBatch]
                               [CMSG_SPACE(sizeof(timespec)) + CMSG_SPACE(sizeof(std::uint32_t))];
  mmsghdr msgs[kBatch];
  std::printf("ready\n");
  std::fflush(stdout);
  while (!g_stop && n < max_frames) {
    for (unsigned i = 0; i < kBatch; ++i) {
      iov[i] = {&frames[i], sizeof(can_frame)};
      msgs[i] = {};
      msgs[i].msg_hdr.msg_iov = &iov[i];
      msgs[i].msg_hdr.msg_iovlen = 1;
      msgs[i].msg_hdr.msg_control = control[i];
      msgs[i].msg_hdr.msg_controllen = sizeof control[i];
    }
    const int got = ::recvmmsg(sock, msgs, kBatch, MSG_WAITFORONE, nullptr);
    if (got < 0) {
      if (errno != EINTR) ++errors;
      continue;
    }
    for (int i = 0; i < got && n < max_frames; ++i) {
      Record& r = records[n++];
      r.id = frames[i].can_id & CAN_EFF_MASK;
      r.len = frames[i].len;
      std::memcpy(r.data, frames[i].data, 8);
      r.ts_ns = 0;
      for (cmsghdr* c = CMSG_FIRSTHDR(&msgs[i].msg_hdr); c != nullptr;
           c = CMSG_NXTHDR(&msgs[i].msg_hdr, c)) {
        if (c->cmsg_level != SOL_SOCKET) continue;
        if (c->cmsg_type == SCM_TIMESTAMPNS) {
          timespec ts{};
          std::memcpy(&ts, CMSG_DATA(c), sizeof ts);
          r.ts_ns = static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
        } else if (c->cmsg_type == SO_RXQ_OVFL) {
          std::memcpy(&dropped, CMSG_DATA(c), sizeof dropped);
        }
      }
    }
  }
  std::FILE* f = std::fopen(out_path.c_str(), "w");
  if (f == nullptr) {
    std::fprintf(stderr, "%s: %s\n", out_path.c_str(), std::strerror(errno));
    return 2;
  }
  std::fprintf(f, "id,ts_ns,data\n");
  for (std::size_t i = 0; i < n; ++i) {
    std::fprintf(f, "%X,%lld,", records[i].id, static_cast<long long>(records[i].ts_ns));
    for (unsigned b = 0; b < records[i].len && b < 8; ++b)
      std::fprintf(f, "%02X", records[i].data[b]);
    std::fputc('\n', f);
  }
  std::fclose(f);
  std::printf("{\"frames\": %zu, \"receive_errors\": %llu, \"socket_drops\": %u}\n", n,
              static_cast<unsigned long long>(errors), dropped);
  return 0;
}
