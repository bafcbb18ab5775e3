// tandem-netdelay: delay, jitter and loss for the packets the kernel queues to an NFQUEUE.
//
// The runner's link faults use `tc netem` where the kernel has it; a kernel built without
// the netem qdisc (CONFIG_NET_SCH_NETEM unset) still has NFQUEUE, and this program does the
// same job from user space: iptables rules in a host's namespace send the packets of its link
// to queue N, and each packet's verdict (accept, or drop with probability loss) is given
// once its delay has passed, delay + uniform(-jitter, +jitter), so the kernel releases it then.
// Raw netlink (linux/netfilter/nfnetlink_queue.h), no extra library.
#include <arpa/inet.h>
#include <linux/netfilter.h>
#include <linux/netfilter/nfnetlink.h>
#include <linux/netfilter/nfnetlink_queue.h>
#include <linux/netlink.h>
#include <poll.h>
#include <time.h>
#include <signal.h>
#include <sys/socket.h>
#include <unistd.h>

#include "tandem/cli/parse.hpp"
#include <cerrno>
#include <chrono>
#include <cstdint>
#include <cstring>
#include <iostream>
#include <queue>
#include <random>
#include <string>
#include <vector>

namespace {

using Clock = std::chrono::steady_clock;
volatile sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

struct Held {
  Clock::time_point due;
  uint64_t order;   // ties keep arrival order
  uint32_t id;
  bool operator>(const Held& o) const { return due != o.due ? due > o.due : order > o.order; }
};

class Queue {
 public:
  explicit Queue(uint16_t number) : number_(number) {
    fd_ = socket(AF_NETLINK, SOCK_RAW, NETLINK_NETFILTER);
    if (fd_ < 0) fail("socket(AF_NETLINK, NETLINK_NETFILTER)");
    sockaddr_nl local{};
    local.nl_family = AF_NETLINK;
    if (bind(fd_, reinterpret_cast<sockaddr*>(&local), sizeof local) < 0) fail("bind netlink");
    int size = 8 << 20;
    setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &size, sizeof size);
    // Without ENOBUFS reports a burst beyond the socket buffer would only be lost silently.
    int one = 1;
    setsockopt(fd_, SOL_NETLINK, NETLINK_NO_ENOBUFS, &one, sizeof one);
    nfqnl_msg_config_cmd bind_cmd{};
    bind_cmd.command = NFQNL_CFG_CMD_BIND;
    config(NFQA_CFG_CMD, &bind_cmd, sizeof bind_cmd);
    nfqnl_msg_config_params params{};
    params.copy_range = htonl(0);
    params.copy_mode = NFQNL_COPY_META;   // the id is all that is needed, not the payload
    config(NFQA_CFG_PARAMS, &params, sizeof params);
    const uint32_t maxlen = htonl(65536);
    config(NFQA_CFG_QUEUE_MAXLEN, &maxlen, sizeof maxlen);
  }
  ~Queue() { close(fd_); }
  int fd() const { return fd_; }

  /// Every packet id waiting in the socket (non-blocking).
  std::vector<uint32_t> receive() {
    std::vector<uint32_t> ids;
    alignas(nlmsghdr) static char buf[1 << 16];
    for (;;) {
      const ssize_t n = recv(fd_, buf, sizeof buf, MSG_DONTWAIT);
      if (n < 0) {
        if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) break;
        fail("recv netlink");
      }
      int len = static_cast<int>(n);
      for (auto* h = reinterpret_cast<nlmsghdr*>(buf); NLMSG_OK(h, len); h = NLMSG_NEXT(h, len)) {
        if (h->nlmsg_type == NLMSG_ERROR) {
          const auto* e = static_cast<const nlmsgerr*>(NLMSG_DATA(h));
          if (e->error != 0) {
            std::cerr << "tandem-netdelay: netlink error " << std::strerror(-e->error) << '\n';
            if (!bound_) std::exit(1);
          }
          continue;
        }
        if ((h->nlmsg_type & 0xff) != NFQNL_MSG_PACKET) continue;
        auto* attr = reinterpret_cast<nlattr*>(static_cast<char*>(NLMSG_DATA(h)) + NLMSG_ALIGN(sizeof(nfgenmsg)));
        int left = static_cast<int>(h->nlmsg_len) - NLMSG_LENGTH(NLMSG_ALIGN(sizeof(nfgenmsg)));
        while (left >= static_cast<int>(sizeof(nlattr)) && attr->nla_len >= sizeof(nlattr) && attr->nla_len <= left) {
          if ((attr->nla_type & NLA_TYPE_MASK) == NFQA_PACKET_HDR) {
            const auto* ph = reinterpret_cast<const nfqnl_msg_packet_hdr*>(reinterpret_cast<char*>(attr) + NLA_HDRLEN);
            ids.push_back(ntohl(ph->packet_id));
          }
          const int step = NLA_ALIGN(attr->nla_len);
          left -= step;
          attr = reinterpret_cast<nlattr*>(reinterpret_cast<char*>(attr) + step);
        }
      }
    }
    return ids;
  }

  void verdict(uint32_t id, uint32_t verdict) {
    struct {
      nlmsghdr h;
      nfgenmsg g;
      nlattr a;
      nfqnl_msg_verdict_hdr v;
    } m{};
    m.h.nlmsg_len = sizeof m;
    m.h.nlmsg_type = (NFNL_SUBSYS_QUEUE << 8) | NFQNL_MSG_VERDICT;
    m.h.nlmsg_flags = NLM_F_REQUEST;
    m.g.nfgen_family = AF_UNSPEC;
    m.g.version = NFNETLINK_V0;
    m.g.res_id = htons(number_);
    m.a.nla_len = sizeof(nlattr) + sizeof(nfqnl_msg_verdict_hdr);
    m.a.nla_type = NFQA_VERDICT_HDR;
    m.v.verdict = htonl(verdict);
    m.v.id = htonl(id);
    send_all(&m, sizeof m);
  }

 private:
  void config(uint16_t type, const void* payload, uint16_t size) {
    std::vector<char> m(NLMSG_SPACE(sizeof(nfgenmsg) + NLA_HDRLEN + NLA_ALIGN(size)), 0);
    auto* h = reinterpret_cast<nlmsghdr*>(m.data());
    h->nlmsg_len = static_cast<uint32_t>(m.size());
    h->nlmsg_type = (NFNL_SUBSYS_QUEUE << 8) | NFQNL_MSG_CONFIG;
    h->nlmsg_flags = NLM_F_REQUEST | NLM_F_ACK;
    auto* g = static_cast<nfgenmsg*>(NLMSG_DATA(h));
    g->nfgen_family = AF_UNSPEC;
    g->version = NFNETLINK_V0;
    g->res_id = htons(number_);
    auto* a = reinterpret_cast<nlattr*>(reinterpret_cast<char*>(g) + NLMSG_ALIGN(sizeof(nfgenmsg)));
    a->nla_len = static_cast<uint16_t>(NLA_HDRLEN + size);
    a->nla_type = type;
    std::memcpy(reinterpret_cast<char*>(a) + NLA_HDRLEN, payload, size);
    send_all(m.data(), m.size());
    // The acknowledgement: an error here (queue taken, no permission) ends the program.
    alignas(nlmsghdr) char buf[512];
    const ssize_t n = recv(fd_, buf, sizeof buf, 0);
    if (n < 0) fail("recv netlink ack");
    const auto* r = reinterpret_cast<nlmsghdr*>(buf);
    if (r->nlmsg_type == NLMSG_ERROR) {
      const auto* e = static_cast<const nlmsgerr*>(NLMSG_DATA(r));
      if (e->error != 0) {
        std::cerr << "tandem-netdelay: queue " << number_ << " configuration (attribute " << type
                  << ") refused: " << std::strerror(-e->error) << '\n';
        std::exit(1);
      }
    }
    if (type == NFQA_CFG_QUEUE_MAXLEN) bound_ = true;
  }
  void send_all(const void* data, size_t size) {
    sockaddr_nl kernel{};
    kernel.nl_family = AF_NETLINK;
    if (sendto(fd_, data, size, 0, reinterpret_cast<sockaddr*>(&kernel), sizeof kernel) < 0 && errno != EINTR) {
      fail("send netlink");
    }
  }
  [[noreturn]] static void fail(const char* what) {
    std::cerr << "tandem-netdelay: " << what << ": " << std::strerror(errno) << '\n';
    std::exit(1);
  }
  uint16_t number_;
  int fd_ = -1;
  bool bound_ = false;
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"tandem-netdelay: delay (and drop) the packets of an NFQUEUE, like tc netem"};
  uint16_t queue = 0;
  double delay_ms = 0, jitter_ms = 0, loss_pct = 0;
  uint32_t seed = 0;
  app.add_option("--queue", queue, "NFQUEUE number (iptables -j NFQUEUE --queue-num N)")->capture_default_str();
  app.add_option("--delay-ms", delay_ms, "delay of every packet, ms")->required()->check(CLI::Range(0.0, 60000.0));
  app.add_option("--jitter-ms", jitter_ms, "uniform jitter, +- ms (may reorder, as netem does)")
      ->check(CLI::Range(0.0, 60000.0));
  app.add_option("--loss-pct", loss_pct, "packets dropped, percent")->check(CLI::Range(0.0, 100.0));
  app.add_option("--seed", seed, "random seed for jitter and loss")->capture_default_str();
  if (const auto code = tandem::cli::parse(app, argc, argv)) return *code;

  struct sigaction sa{};
  sa.sa_handler = on_signal;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);

  Queue q(queue);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::priority_queue<Held, std::vector<Held>, std::greater<>> held;
  uint64_t order = 0, delayed = 0, dropped = 0;
  size_t most_held = 0;
  std::cout << "tandem-netdelay: queue " << queue << ", delay " << delay_ms << " ms, jitter " << jitter_ms
            << " ms, loss " << loss_pct << " %" << std::endl;
  while (!g_stop) {
    const auto now = Clock::now();
    while (!held.empty() && held.top().due <= now) {
      q.verdict(held.top().id, NF_ACCEPT);
      held.pop();
    }
    timespec timeout{0, 100'000'000};
    if (!held.empty()) {
      const auto wait = std::chrono::duration_cast<std::chrono::nanoseconds>(held.top().due - now).count();
      timeout = {static_cast<time_t>(wait / 1'000'000'000), static_cast<long>(wait % 1'000'000'000)};
    }
    pollfd p{q.fd(), POLLIN, 0};
    if (ppoll(&p, 1, &timeout, nullptr) > 0) {
      const auto arrived = Clock::now();
      for (uint32_t id : q.receive()) {
        if (loss_pct > 0 && unit(rng) * 100.0 < loss_pct) {
          q.verdict(id, NF_DROP);
          ++dropped;
          continue;
        }
        double ms = delay_ms + (jitter_ms > 0 ? (unit(rng) * 2.0 - 1.0) * jitter_ms : 0.0);
        if (ms < 0) ms = 0;
        held.push({arrived + std::chrono::microseconds(static_cast<int64_t>(ms * 1000.0)), order++, id});
        ++delayed;
      }
      most_held = std::max(most_held, held.size());
    }
  }
  // Release what is held: the link goes back to normal.
  while (!held.empty()) {
    q.verdict(held.top().id, NF_ACCEPT);
    held.pop();
  }
  std::cout << "tandem-netdelay: stopped: " << delayed << " packets delayed, " << dropped << " dropped, at most "
            << most_held << " held" << std::endl;
  return 0;
}
