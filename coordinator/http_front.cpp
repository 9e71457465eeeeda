// The HTTP front (http_front.h): the reader thread that collects request
// heads, the lanes that run httplib's process_request on complete heads, and
// the Stream that gives httplib a connection's buffered bytes first and the
// socket after, under the front's timeouts.
#include "coordinator/http_front.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <poll.h>
#include <spdlog/spdlog.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <list>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace relief::coordinator {

namespace {

using Clock = std::chrono::steady_clock;

/// The reader's bytes per recv() while a head is incomplete.
constexpr std::size_t kReadChunk = 16384;
/// The reader wakes at least this often (to notice stop_front()).
constexpr int kMaxPollMs = 1000;
/// Requests served on one connection before it is closed (httplib's
/// keep-alive count, made larger: idle connections cost no thread here).
constexpr int kMaxRequestsPerConnection = 1000;
/// A refusal's Retry-After, seconds.
constexpr int kRetryAfterS = 1;
constexpr const char* kHeadEnd = "\r\n\r\n";
/// A connection closed after a refusal that left its body unread first
/// takes and drops what the client still sends, for this long and up to
/// this many bytes (a "lingering close"), so that the client, still
/// writing, reads the refusal instead of a reset.
constexpr int kLingerMs = 2000;
constexpr std::size_t kLingerBytes = 64u << 20;

enum class Lane { kHealth, kWorker, kClient };
constexpr int kLanes = 3;

int ms_until(Clock::time_point t) {
  const auto d = std::chrono::duration_cast<std::chrono::milliseconds>(t - Clock::now()).count();
  return static_cast<int>(std::clamp<long long>(d, 0, kMaxPollMs));
}

/// The lane of a request, from the path of its request line ("GET /x ...").
Lane lane_of(const std::string& head) {
  const std::size_t sp = head.find(' ');
  if (sp == std::string::npos) return Lane::kClient;
  const std::size_t end = head.find_first_of(" ?\r", sp + 1);
  const std::string path = head.substr(sp + 1, end == std::string::npos ? 0 : end - sp - 1);
  if (path == "/healthz" || path == "/metrics") return Lane::kHealth;
  if (path.rfind("/v1/workers/", 0) == 0 || path.rfind("/v1/leases", 0) == 0) return Lane::kWorker;
  return Lane::kClient;
}

/// A short reply written by the front itself (the socket is non-blocking: a
/// reply that does not fit the send buffer at once is cut, which only a
/// client that sends and never reads could see).
void send_refusal(int fd, int status, const char* reason, const std::string& message) {
  const std::string body =
      R"({"error":{"code":")" + std::string(reason) + R"(","message":")" + message + R"("}})";
  std::string r = "HTTP/1.1 " + std::to_string(status) + " " + reason + "\r\n";
  r += "Content-Type: application/json\r\nConnection: close\r\n";
  if (status == 503) r += "Retry-After: " + std::to_string(kRetryAfterS) + "\r\n";
  r += "Content-Length: " + std::to_string(body.size()) + "\r\n\r\n" + body;
  [[maybe_unused]] const ssize_t n = ::send(fd, r.data(), r.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
}

void address_of(int fd, bool peer, std::string& ip, int& port) {
  sockaddr_storage a{};
  socklen_t len = sizeof(a);
  const int rc = peer ? ::getpeername(fd, reinterpret_cast<sockaddr*>(&a), &len)
                      : ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  if (rc != 0) return;
  char host[NI_MAXHOST], serv[NI_MAXSERV];
  if (::getnameinfo(reinterpret_cast<sockaddr*>(&a), len, host, sizeof(host), serv, sizeof(serv),
                    NI_NUMERICHOST | NI_NUMERICSERV) == 0) {
    ip = host;
    port = std::atoi(serv);
  }
}

/// One client connection: its socket, the bytes read but not yet consumed,
/// and the deadline of what it waits for now.
struct Conn {
  int fd = -1;
  std::string buf;
  std::size_t off = 0;  ///< buf[0, off) is consumed
  Clock::time_point deadline;
  bool head_started = false;  ///< bytes of the next head have arrived
  bool close_after = false;
  bool lingering = false;  ///< replied and shut for writing: draining until closed
  std::size_t drained = 0;
  bool failed = false;  ///< a read or write timed out or failed
  int requests = 0;
  std::size_t pending() const { return buf.size() - off; }
  bool head_complete() const { return buf.find(kHeadEnd, off) != std::string::npos; }
  ~Conn() {
    if (fd >= 0) {
      ::shutdown(fd, SHUT_RDWR);
      ::close(fd);
    }
  }
};

thread_local Conn* tl_conn = nullptr;

/// httplib's view of a connection while a lane thread serves one request.
class ConnStream : public httplib::Stream {
 public:
  ConnStream(Conn& c, int io_timeout_ms) : c_(c), io_ms_(io_timeout_ms) {}

  bool is_readable() const override { return c_.pending() > 0 || wait(POLLIN); }
  bool is_writable() const override { return wait(POLLOUT); }

  ssize_t read(char* ptr, std::size_t size) override {
    if (c_.pending() > 0) {
      const std::size_t n = std::min(size, c_.pending());
      std::memcpy(ptr, c_.buf.data() + c_.off, n);
      c_.off += n;
      if (c_.off == c_.buf.size()) {
        c_.buf.clear();
        c_.off = 0;
      }
      return static_cast<ssize_t>(n);
    }
    for (;;) {
      if (!wait(POLLIN)) return fail();
      const ssize_t n = ::recv(c_.fd, ptr, size, 0);
      if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) continue;
      if (n <= 0) return n == 0 ? 0 : fail();
      return n;
    }
  }

  ssize_t write(const char* ptr, std::size_t size) override {
    for (;;) {
      if (!wait(POLLOUT)) return fail();
      const ssize_t n = ::send(c_.fd, ptr, size, MSG_NOSIGNAL);
      if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) continue;
      if (n < 0) return fail();
      return n;
    }
  }

  void get_remote_ip_and_port(std::string& ip, int& port) const override {
    address_of(c_.fd, true, ip, port);
  }
  void get_local_ip_and_port(std::string& ip, int& port) const override {
    address_of(c_.fd, false, ip, port);
  }
  socket_t socket() const override { return c_.fd; }

 private:
  /// Waits for the socket under the per-operation timeout and the request's
  /// deadline, whichever comes first.
  bool wait(short events) const {
    if (c_.failed) return false;
    const auto until = std::min(c_.deadline, Clock::now() + std::chrono::milliseconds(io_ms_));
    for (;;) {
      pollfd p{c_.fd, events, 0};
      const auto left =
          std::chrono::duration_cast<std::chrono::milliseconds>(until - Clock::now()).count();
      if (left <= 0) return false;
      const int rc = ::poll(&p, 1, static_cast<int>(left));
      if (rc < 0 && errno == EINTR) continue;
      return rc > 0;
    }
  }
  ssize_t fail() {
    c_.failed = true;
    return -1;
  }

  Conn& c_;
  int io_ms_;
};

}  // namespace

struct GuardedServer::Front {
  Front(GuardedServer& s, const FrontLimits& l) : server(s), lim(l) {
    int p[2];
    if (::pipe2(p, O_NONBLOCK | O_CLOEXEC) != 0) throw std::runtime_error("pipe2 failed");
    wake_r = p[0];
    wake_w = p[1];
    const int threads[kLanes] = {std::max(1, l.health_threads), std::max(1, l.worker_threads),
                                 std::max(1, l.client_threads)};
    for (int lane = 0; lane < kLanes; ++lane)
      for (int i = 0; i < threads[lane]; ++i) pool.emplace_back([this, lane] { serve(lane); });
    reader = std::thread([this] { read_heads(); });
  }

  ~Front() {
    stop();
    ::close(wake_r);
    ::close(wake_w);
  }

  GuardedServer& server;
  FrontLimits lim;
  int wake_r = -1, wake_w = -1;
  std::thread reader;
  std::vector<std::thread> pool;

  std::mutex mu;
  std::condition_variable lane_cv[kLanes];
  std::deque<std::unique_ptr<Conn>> lane_queue[kLanes];
  std::vector<std::unique_ptr<Conn>> inbox;  ///< for the reader: new and returning connections
  bool stopping = false;
  std::atomic<int> open{0};
  std::atomic<std::uint64_t> head_timeouts{0}, refused_busy{0}, refused_head_size{0};

  void wake() {
    const char b = 1;
    [[maybe_unused]] const ssize_t n = ::write(wake_w, &b, 1);
  }

  /// The listener thread: a new connection joins the reader's, or is refused
  /// with 503 when there are too many.
  void accept_conn(int fd) {
    auto c = std::make_unique<Conn>();
    c->fd = fd;
    ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) | O_NONBLOCK);
    if (open.load() >= static_cast<int>(lim.max_connections)) {
      refused_busy++;
      send_refusal(fd, 503, "busy",
                   "the server has " + std::to_string(lim.max_connections) +
                       " connections open; retry later");
      return;  // ~Conn closes it
    }
    open++;
    c->deadline = Clock::now() + std::chrono::milliseconds(lim.head_timeout_ms);
    c->head_started = true;
    give_to_reader(std::move(c));
  }

  void give_to_reader(std::unique_ptr<Conn> c) {
    {
      std::lock_guard lock(mu);
      if (stopping) {
        open--;
        return;
      }
      inbox.push_back(std::move(c));
    }
    wake();
  }

  void close_conn(std::unique_ptr<Conn>& c) {
    if (c) open--;
    c.reset();
  }

  /// The reader: every connection without a complete head, polled until its
  /// head is complete (then to its lane), its deadline passes (408), its head
  /// grows too large (431) or the client goes away.
  void read_heads() {
    std::list<std::unique_ptr<Conn>> conns;
    std::vector<pollfd> fds;
    std::vector<std::list<std::unique_ptr<Conn>>::iterator> which;
    char chunk[kReadChunk];
    for (;;) {
      {
        std::lock_guard lock(mu);
        if (stopping) break;
        for (auto& c : inbox) conns.push_back(std::move(c));
        inbox.clear();
      }
      // Heads already buffered (a pipelined request) go on at once.
      for (auto it = conns.begin(); it != conns.end();) {
        if (!(*it)->lingering && (*it)->head_complete()) {
          to_lane(*it);
          it = conns.erase(it);
        } else {
          ++it;
        }
      }
      fds.assign(1, pollfd{wake_r, POLLIN, 0});
      which.clear();
      int timeout = kMaxPollMs;
      for (auto it = conns.begin(); it != conns.end(); ++it) {
        fds.push_back(pollfd{(*it)->fd, POLLIN, 0});
        which.push_back(it);
        timeout = std::min(timeout, ms_until((*it)->deadline));
      }
      const int rc = ::poll(fds.data(), fds.size(), timeout);
      if (rc < 0 && errno != EINTR) {
        spdlog::error("http front: poll: {}", std::strerror(errno));
        std::this_thread::sleep_for(std::chrono::milliseconds(kMaxPollMs / 10));
      }
      if (fds[0].revents) {
        char drain[64];
        while (::read(wake_r, drain, sizeof(drain)) > 0) {
        }
      }
      const auto now = Clock::now();
      for (std::size_t i = 1; i < fds.size(); ++i) {
        auto it = which[i - 1];
        std::unique_ptr<Conn>& c = *it;
        bool drop = false;
        if (c->lingering) {
          if (fds[i].revents) {
            const ssize_t n = ::recv(c->fd, chunk, sizeof(chunk), 0);
            if (n > 0) c->drained += static_cast<std::size_t>(n);
            drop = n == 0 || (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR);
          }
          if (drop || now >= c->deadline || c->drained > kLingerBytes) {
            close_conn(c);
            conns.erase(it);
          }
          continue;
        }
        if (fds[i].revents) {
          const ssize_t n = ::recv(c->fd, chunk, sizeof(chunk), 0);
          if (n == 0 || (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR)) {
            drop = true;
          } else if (n > 0) {
            if (!c->head_started) {
              c->head_started = true;
              c->deadline = now + std::chrono::milliseconds(lim.head_timeout_ms);
            }
            c->buf.append(chunk, static_cast<std::size_t>(n));
          }
        }
        if (!drop && c->head_complete()) {
          if (c->buf.find(kHeadEnd, c->off) - c->off > lim.max_head_bytes) {
            refused_head_size++;
            send_refusal(c->fd, 431, "head_too_large",
                         "the request line and headers are over " +
                             std::to_string(lim.max_head_bytes) + " bytes");
            drop = true;
          } else {
            to_lane(c);
            conns.erase(it);
            continue;
          }
        } else if (!drop && c->pending() > lim.max_head_bytes) {
          refused_head_size++;
          send_refusal(c->fd, 431, "head_too_large",
                       "the request line and headers are over " +
                           std::to_string(lim.max_head_bytes) + " bytes");
          drop = true;
        } else if (!drop && now >= c->deadline) {
          if (c->head_started) {
            head_timeouts++;
            send_refusal(c->fd, 408, "request_timeout",
                         "the request line and headers did not arrive within " +
                             std::to_string(lim.head_timeout_ms) + " ms");
          }
          drop = true;  // an idle kept-alive connection just closes
        }
        if (drop) {
          close_conn(c);
          conns.erase(it);
        }
      }
    }
    for (auto& c : conns) close_conn(c);
  }

  /// A complete head: queued for its lane's threads, or 503 when the queue
  /// is full.
  void to_lane(std::unique_ptr<Conn>& c) {
    const int lane = static_cast<int>(lane_of(c->buf.substr(c->off, c->buf.find('\n', c->off))));
    std::unique_lock lock(mu);
    if (lane_queue[lane].size() >= lim.max_queued) {
      lock.unlock();
      refused_busy++;
      send_refusal(c->fd, 503, "busy", "too many requests are waiting; retry later");
      close_conn(c);
      return;
    }
    lane_queue[lane].push_back(std::move(c));
    lane_cv[lane].notify_one();
  }

  /// A lane's thread: one request per turn, then the connection goes back
  /// to the reader for the next one (or closes).
  void serve(int lane) {
    for (;;) {
      std::unique_ptr<Conn> c;
      {
        std::unique_lock lock(mu);
        lane_cv[lane].wait(lock, [&] { return stopping || !lane_queue[lane].empty(); });
        if (stopping) return;
        c = std::move(lane_queue[lane].front());
        lane_queue[lane].pop_front();
      }
      c->deadline = Clock::now() + std::chrono::milliseconds(lim.request_timeout_ms);
      const bool last = ++c->requests >= kMaxRequestsPerConnection;
      bool connection_closed = false;
      bool ok = false;
      ConnStream strm(*c, lim.io_timeout_ms);
      tl_conn = c.get();
      try {
        ok = server.process_request(strm, last, connection_closed, nullptr);
      } catch (const std::exception& e) {
        spdlog::error("http front: {}", e.what());
      }
      tl_conn = nullptr;
      if (c->close_after && !c->failed) {
        ::shutdown(c->fd, SHUT_WR);
        c->lingering = true;
        c->deadline = Clock::now() + std::chrono::milliseconds(kLingerMs);
        give_to_reader(std::move(c));
        continue;
      }
      if (!ok || last || connection_closed || c->failed) {
        close_conn(c);
        continue;
      }
      c->buf.erase(0, c->off);
      c->off = 0;
      c->head_started = c->pending() > 0;
      c->deadline = Clock::now() + std::chrono::milliseconds(c->head_started ? lim.head_timeout_ms
                                                                             : lim.idle_timeout_ms);
      give_to_reader(std::move(c));
    }
  }

  void stop() {
    {
      std::lock_guard lock(mu);
      if (stopping && !reader.joinable()) return;
      stopping = true;
    }
    wake();
    for (auto& cv : lane_cv) cv.notify_all();
    if (reader.joinable()) reader.join();
    for (std::thread& t : pool)
      if (t.joinable()) t.join();
    pool.clear();
    std::lock_guard lock(mu);
    for (auto& c : inbox) close_conn(c);
    inbox.clear();
    for (auto& q : lane_queue) {
      for (auto& c : q) close_conn(c);
      q.clear();
    }
  }
};

namespace {

/// httplib's listener hands each accepted socket to the task queue; this one
/// runs the hand-off at once on the listener thread, where
/// process_and_close_socket gives the socket to the front without blocking.
class InlineQueue : public httplib::TaskQueue {
 public:
  void enqueue(std::function<void()> fn) override { fn(); }
  void shutdown() override {}
};

}  // namespace

GuardedServer::GuardedServer(const FrontLimits& limits)
    : front_(std::make_unique<Front>(*this, limits)) {
  new_task_queue = [] { return new InlineQueue; };
}

GuardedServer::~GuardedServer() { stop_front(); }

void GuardedServer::stop_front() {
  if (front_) front_->stop();
}

FrontCounters GuardedServer::counters() const {
  FrontCounters out;
  out.head_timeouts = front_->head_timeouts;
  out.refused_busy = front_->refused_busy;
  out.refused_head_size = front_->refused_head_size;
  out.open_connections = front_->open;
  return out;
}

void GuardedServer::close_after_reply() {
  if (tl_conn) tl_conn->close_after = true;
}

bool GuardedServer::process_and_close_socket(socket_t sock) {
  front_->accept_conn(sock);
  return true;
}

}  // namespace relief::coordinator
