// controller.type: external over LCM (include/duav/lcm_controller_link.hpp, docs/offboard.md).
#include "duav/lcm_controller_link.hpp"

#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <iostream>
#include <sstream>

#include <lcm/lcm.h>

#include "duav/config.hpp"
#include "duav/controller_input_t.hpp"
#include "duav/controller_output_t.hpp"
#include "duav/error.hpp"
#include "duav/lcm_sinks.hpp"
#include "duav/pacer.hpp"

namespace duav {
namespace {

constexpr const char* kPrivateGroup = "239.255.76.67";

/// The controller process duav started for the run: stopped by its pid, never by name.
class ChildProcess {
 public:
  ChildProcess(const std::vector<std::string>& argv, const std::string& url,
               const std::string& channel) {
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    std::cout.flush();
    std::cerr.flush();
    pid_ = fork();
    if (pid_ < 0) throw Error(std::string("external controller: fork: ") + std::strerror(errno));
    if (pid_ == 0) {
      // A duav_run that dies without its destructors (SIGKILL) takes the controller along.
      prctl(PR_SET_PDEATHSIG, SIGTERM);
      setenv("DUAV_CONTROLLER_LCM_URL", url.c_str(), 1);
      setenv("DUAV_CONTROLLER_CHANNEL", channel.c_str(), 1);
      // Ctrl-C in the terminal reaches the whole process group: duav_run lands by itself and
      // stops the controller afterwards (SIGTERM), which need not print a traceback meanwhile.
      signal(SIGINT, SIG_IGN);
      execvp(args[0], args.data());
      std::fprintf(stderr, "duav: cannot start the external controller %s: %s\n", args[0],
                   std::strerror(errno));
      _exit(127);
    }
  }
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  ~ChildProcess() {
    if (exited_) return;
    kill(pid_, SIGTERM);
    const std::int64_t give_up = monotonic_ns() + 2'000'000'000;
    while (!poll_exit() && monotonic_ns() < give_up) {
      timespec ts{0, 10'000'000};
      nanosleep(&ts, nullptr);
    }
    if (!exited_) {
      kill(pid_, SIGKILL);
      int status = 0;
      waitpid(pid_, &status, 0);
    }
  }

  /// Non-empty once the process has exited.
  std::string failure() {
    if (!exited_) poll_exit();
    if (!exited_) return {};
    std::ostringstream os;
    os << "the controller process (pid " << pid_ << ") ";
    if (WIFEXITED(status_)) {
      os << "exited with status " << WEXITSTATUS(status_);
    } else if (WIFSIGNALED(status_)) {
      os << "was killed by signal " << WTERMSIG(status_);
    } else {
      os << "ended";
    }
    return os.str();
  }

  pid_t pid() const { return pid_; }

 private:
  bool poll_exit() {
    if (exited_) return true;
    if (waitpid(pid_, &status_, WNOHANG) == pid_) exited_ = true;
    return exited_;
  }
  pid_t pid_ = -1;
  int status_ = 0;
  bool exited_ = false;
};

class LcmControllerLink final : public ControllerLink {
 public:
  LcmControllerLink(const std::string& url, const std::string& channel,
                    const std::vector<std::string>& command)
      : url_(url), channel_(channel), reply_channel_(channel + "_REPLY"), command_(command) {}
  ~LcmControllerLink() override {
    child_.reset();  // the controller first, while the bus it talks on still exists
    if (lcm_ != nullptr) {
      lcm_unsubscribe(lcm_, subscription_);
      lcm_destroy(lcm_);
    }
  }

  void send(const ControllerRequest& r) override {
    if (lcm_ == nullptr) open();
    controller_input_t msg;
    msg.utime = static_cast<std::int64_t>(std::llround(r.input.t_s * 1e6));
    msg.tick = r.tick;
    msg.t_s = r.input.t_s;
    msg.dt_s = r.input.dt_s;
    msg.z_mm = r.input.z_mm;
    msg.zdot_mm_s = r.input.zdot_mm_s;
    msg.z_d_mm = r.input.ref.z_mm;
    msg.zdot_d_mm_s = r.input.ref.zdot_mm_s;
    msg.zddot_d_mm_s2 = r.input.ref.zddot_mm_s2;
    msg.last_tau_u_requested_us = r.last_tau_u_requested_us;
    msg.last_tau_u_applied_us = r.last_tau_u_applied_us;
    const int size = msg.getEncodedSize();
    buffer_.resize(static_cast<std::size_t>(size));
    msg.encode(buffer_.data(), 0, size);
    lcm_publish(lcm_, channel_.c_str(), buffer_.data(), static_cast<unsigned>(size));
  }

  Received receive(std::int64_t deadline_ns, ControllerReply& reply) override {
    if (lcm_ == nullptr) open();
    const int fd = lcm_get_fileno(lcm_);
    for (;;) {
      if (pending_ != Received::kNothing) {
        const Received got = pending_;
        pending_ = Received::kNothing;
        if (got == Received::kReply) reply = pending_reply_;
        return got;
      }
      const std::int64_t left = deadline_ns - monotonic_ns();
      if (left <= 0) return Received::kNothing;
      pollfd p{fd, POLLIN, 0};
      timespec ts{static_cast<time_t>(left / 1'000'000'000),
                  static_cast<long>(left % 1'000'000'000)};
      const int ready = ppoll(&p, 1, &ts, nullptr);
      if (ready < 0 && errno != EINTR)
        throw Error(std::string("external controller: poll: ") + std::strerror(errno));
      if (ready > 0) lcm_handle(lcm_);
    }
  }

  std::int64_t now_ns() const override { return monotonic_ns(); }

  std::string describe() const override {
    std::string s = channel_ + " (replies on " + reply_channel_ + ") at " + url_;
    if (child_) s += ", controller pid " + std::to_string(child_->pid());
    return s;
  }

  std::string peer_failure() override { return child_ ? child_->failure() : std::string(); }

 private:
  /// The bus, its receive thread and the controller process, at the first send (the ping of
  /// reset(), once the process has started): on the rig the loop thread is SCHED_FIFO by then
  /// (hardware.realtime_priority), and LCM's receive thread and the started controller inherit
  /// its scheduling.
  void open() {
    lcm_ = lcm_create(url_.c_str());
    if (lcm_ == nullptr) {
      throw Error("external controller: cannot reach the LCM bus " + url_ +
                  " (for udpm on a machine without a network: sudo ip link set lo multicast on; "
                  "sudo ip route add 224.0.0.0/4 dev lo; see docs/offboard.md)");
    }
    subscription_ =
        lcm_subscribe(lcm_, reply_channel_.c_str(), &LcmControllerLink::on_message, this);
    // Started only now, so that its first reply finds a subscriber.
    if (!command_.empty()) child_ = std::make_unique<ChildProcess>(command_, url_, channel_);
  }

  static void on_message(const lcm_recv_buf_t* rbuf, const char* /*channel*/, void* user) {
    auto* self = static_cast<LcmControllerLink*>(user);
    controller_output_t msg;
    if (msg.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) {
      self->pending_ = Received::kUndecodable;
      return;
    }
    ControllerReply& r = self->pending_reply_;
    r.tick = msg.tick;
    r.tau_u_us = msg.tau_u_us;
    ControllerTelemetry& t = r.telemetry;
    t.sigma = msg.sigma;  // NaN on the wire: not given, as in ControllerTelemetry
    t.kp = msg.kp;
    t.ki = msg.ki;
    t.kd = msg.kd;
    t.integral = msg.integral;
    t.k = msg.k;
    t.delta = msg.delta;
    for (int i = 0; i < 3; ++i) {
      t.mu_k[static_cast<std::size_t>(i)] = msg.mu_k[i];
      t.mu_delta[static_cast<std::size_t>(i)] = msg.mu_delta[i];
    }
    t.tau_v = msg.tau_v_mm_s2;
    self->pending_ = Received::kReply;
  }

  std::string url_, channel_, reply_channel_;
  std::vector<std::string> command_;
  lcm_t* lcm_ = nullptr;
  lcm_subscription_t* subscription_ = nullptr;
  std::unique_ptr<ChildProcess> child_;
  std::vector<std::uint8_t> buffer_;
  Received pending_ = Received::kNothing;
  ControllerReply pending_reply_;
};

std::unique_ptr<Controller> make_lcm_external_controller(const ExternalControllerParams& params) {
  const ControllerEndpoint at = resolve_controller_endpoint(params);
  return make_external_controller(
      params, make_lcm_controller_link(at.url, at.channel, params.command), std::cerr);
}

}  // namespace

std::unique_ptr<ControllerLink> make_lcm_controller_link(const std::string& url,
                                                         const std::string& channel,
                                                         const std::vector<std::string>& command) {
  return std::make_unique<LcmControllerLink>(url, channel, command);
}

std::string private_controller_url() {
  // Binding without SO_REUSEADDR fails on a port that any LCM udpm instance holds (LCM binds
  // with it), so the port found here is free of every other run on this machine.
  const int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
  if (fd < 0) throw Error(std::string("external controller: socket: ") + std::strerror(errno));
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = 0;
  a.sin_addr.s_addr = htonl(INADDR_ANY);
  socklen_t len = sizeof a;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 ||
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) != 0) {
    const std::string why = std::strerror(errno);
    ::close(fd);
    throw Error("external controller: no free UDP port: " + why);
  }
  ::close(fd);
  return std::string("udpm://") + kPrivateGroup + ":" + std::to_string(ntohs(a.sin_port)) +
         "?ttl=0";
}

ControllerEndpoint resolve_controller_endpoint(const ExternalControllerParams& params) {
  ControllerEndpoint at;
  at.channel = params.channel;
  if (!params.command.empty()) {
    // duav starts the controller and tells it where to listen: a port and a channel of this run
    // alone, so that parallel runs (a sweep, two terminals) never cross.
    static std::atomic<int> runs{0};
    at.channel += "_" + std::to_string(getpid()) + "_" + std::to_string(runs++);
    at.url = params.lcm_url.empty() ? private_controller_url() : params.lcm_url;
  } else {
    TelemetryParams t;
    t.lcm_url = params.lcm_url;
    at.url = resolve_lcm_url(t);
  }
  return at;
}

void enable_external_controllers() {
  set_external_controller_factory(&make_lcm_external_controller);
}

}  // namespace duav
