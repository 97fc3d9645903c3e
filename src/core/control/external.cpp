// controller.type: external (include/duav/external_controller.hpp, docs/offboard.md): the rules
// by which a reply from another process becomes tau_u. The transport is a ControllerLink.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <sstream>

#include "duav/error.hpp"
#include "duav/external_controller.hpp"

namespace duav {

const char* to_string(ExternalControllerParams::Timing timing) {
  switch (timing) {
    case ExternalControllerParams::Timing::kAuto:
      return "auto";
    case ExternalControllerParams::Timing::kLockstep:
      return "lockstep";
    case ExternalControllerParams::Timing::kDeadline:
      return "deadline";
  }
  return "?";
}

namespace {

constexpr std::int64_t kNsPerS = 1'000'000'000;
/// While a reply is overdue by this much the request is sent again: a controller that subscribed
/// after the first send (a starting process) or a lost datagram would otherwise stall lockstep.
/// Controllers answer a repeated tick with their previous reply (controller_input_t.lcm).
constexpr std::int64_t kResendIntervalNs = 50'000'000;
/// Rejected replies logged one by one; the rest are only counted.
constexpr std::int64_t kLoggedRejections = 10;

std::int64_t to_ns(double s) {
  return static_cast<std::int64_t>(std::llround(s * static_cast<double>(kNsPerS)));
}

class ExternalController final : public Controller {
 public:
  ExternalController(const ExternalControllerParams& p, std::unique_ptr<ControllerLink> link,
                     std::ostream& log)
      : p_(p), link_(std::move(link)), log_(log) {
    if (!link_) throw Error("external controller: no link");
    if (p_.timing == ExternalControllerParams::Timing::kAuto) {
      p_.timing = ExternalControllerParams::Timing::kLockstep;
    }
  }

  const char* name() const override { return "external"; }

  void reset() override {
    tick_ = 0;
    missed_ = late_ = rejected_ = 0;
    consecutive_misses_ = 0;
    fault_.clear();
    last_requested_us_ = 0.0;
    last_applied_us_ = p_.initial_hold_tau_u_us;
    last_applied_known_ = false;
    last_accepted_tick_ = -2;
    telemetry_ = ControllerTelemetry{};
    // First contact before tick 0, in either timing: a controller that is not there yet (a
    // starting process) must not turn the first ticks into misses.
    ControllerRequest ping;
    ping.tick = -1;
    const std::int64_t deadline = link_->now_ns() + to_ns(p_.timeout_s);
    if (!exchange(ping, deadline, true)) {
      std::ostringstream os;
      os << "external controller: no answer to the ping on " << link_->describe() << " within "
         << p_.timeout_s << " s (controller.external.timeout_s); is the controller running?";
      throw Error(os.str());
    }
  }

  double update(const ControllerInput& in) override {
    ControllerRequest req;
    req.tick = tick_++;
    req.input = in;
    // What the chain received and applied on the previous tick (0 and 0 at tick 0).
    req.last_tau_u_requested_us = req.tick == 0 ? 0.0 : last_requested_us_;
    req.last_tau_u_applied_us = req.tick == 0 ? 0.0 : last_applied_us_;
    const bool lockstep = p_.timing == ExternalControllerParams::Timing::kLockstep;
    const double wait_s =
        lockstep ? p_.timeout_s : (p_.deadline_s > 0.0 ? p_.deadline_s : 0.5 * in.dt_s);
    const std::int64_t deadline = link_->now_ns() + to_ns(wait_s);

    double tau_u_us;
    if (exchange(req, deadline, lockstep)) {
      tau_u_us = accepted_.tau_u_us;
      telemetry_ = accepted_.telemetry;
      consecutive_misses_ = 0;
    } else {
      if (lockstep && !answered_) {
        std::ostringstream os;
        os << "external controller: no reply for tick " << req.tick << " on " << link_->describe()
           << " within " << p_.timeout_s << " s (controller.external.timeout_s)";
        throw Error(os.str());
      }
      // A miss: hold the command the actuator is applying (the ESC minimum before any reply).
      ++missed_;
      ++consecutive_misses_;
      tau_u_us = last_applied_known_ ? last_applied_us_ : p_.initial_hold_tau_u_us;
      if (consecutive_misses_ > p_.hold_ticks && fault_.empty()) {
        std::ostringstream os;
        os << "external controller: no valid reply for " << consecutive_misses_
           << " consecutive ticks (controller.external.hold_ticks " << p_.hold_ticks << "); missed "
           << missed_ << ", late " << late_ << ", rejected " << rejected_;
        fault_ = os.str();
      }
    }
    last_requested_us_ = tau_u_us;
    return tau_u_us;
  }

  void on_applied(double tau_u_applied_us) override {
    last_applied_us_ = tau_u_applied_us;
    last_applied_known_ = true;
  }

  const ControllerTelemetry& telemetry() const override { return telemetry_; }

  Counters counters() const override {
    return {{"external_missed_ticks", missed_},
            {"external_late_replies", late_},
            {"external_rejected_replies", rejected_}};
  }

  bool faulted() const override { return !fault_.empty(); }
  std::string fault() const override { return fault_; }

 private:
  /// Sends `req` and waits until `deadline` for its reply. Returns true with accepted_ set for a
  /// valid reply. answered_ tells whether the controller answered this tick at all (a rejected
  /// reply is an answer: lockstep then does not wait for another). resend: send again every
  /// kResendIntervalNs while waiting.
  bool exchange(const ControllerRequest& req, std::int64_t deadline, bool resend) {
    answered_ = false;
    link_->send(req);
    std::int64_t next_send = link_->now_ns() + kResendIntervalNs;
    for (;;) {
      const std::int64_t wake = resend ? std::min(deadline, next_send) : deadline;
      ControllerReply reply;
      const ControllerLink::Received got = link_->receive(wake, reply);
      if (got == ControllerLink::Received::kNothing) {
        const std::int64_t now = link_->now_ns();
        if (p_.timing == ExternalControllerParams::Timing::kLockstep || req.tick < 0) {
          // Lockstep (and the ping) would only wait out the timeout for a controller that is gone.
          // In deadline timing the miss rules decide, so that the rig holds and then lands.
          const std::string gone = link_->peer_failure();
          if (!gone.empty()) throw Error("external controller: " + gone);
        }
        if (now >= deadline) return false;
        if (resend && now >= next_send) {
          link_->send(req);
          next_send = now + kResendIntervalNs;
        }
        continue;
      }
      if (got == ControllerLink::Received::kUndecodable) {
        reject(req.tick, "a message that is not a controller_output_t");
        continue;
      }
      if (reply.tick < req.tick) {
        // The answer to an earlier tick (or the ping, answered again after a resend): late in
        // deadline timing; a duplicate of an accepted reply in lockstep. Never applied.
        if (reply.tick >= 0 && !(resend && reply.tick == last_accepted_tick_)) ++late_;
        continue;
      }
      if (reply.tick > req.tick) {
        std::ostringstream os;
        os << "a reply for tick " << reply.tick << ", which was never asked";
        reject(req.tick, os.str());
        continue;
      }
      answered_ = true;
      if (req.tick < 0) return true;  // the ping: any answer is contact
      if (!std::isfinite(reply.tau_u_us)) {
        reject(req.tick, "a non-finite tau_u");
        return false;
      }
      if (std::fabs(reply.tau_u_us) > p_.max_abs_tau_u_us) {
        std::ostringstream os;
        os << "tau_u " << reply.tau_u_us << " us beyond controller.external.max_abs_tau_u_us "
           << p_.max_abs_tau_u_us;
        reject(req.tick, os.str());
        return false;
      }
      accepted_ = reply;
      last_accepted_tick_ = reply.tick;
      return true;
    }
  }

  void reject(std::int64_t tick, const std::string& why) {
    ++rejected_;
    if (rejected_ <= kLoggedRejections) {
      log_ << "duav: external controller: tick " << tick << ": rejected " << why
           << " (never applied)";
      if (rejected_ == kLoggedRejections) log_ << "; further rejections are only counted";
      log_ << "\n";
    }
  }

  ExternalControllerParams p_;
  std::unique_ptr<ControllerLink> link_;
  std::ostream& log_;
  std::int64_t tick_ = 0;
  std::int64_t missed_ = 0, late_ = 0, rejected_ = 0;
  int consecutive_misses_ = 0;
  std::string fault_;
  double last_requested_us_ = 0.0;
  double last_applied_us_ = 0.0;
  bool last_applied_known_ = false;
  bool answered_ = false;
  std::int64_t last_accepted_tick_ = -2;
  ControllerReply accepted_;
  ControllerTelemetry telemetry_;
};

std::atomic<ExternalControllerFactory>& factory_slot() {
  static std::atomic<ExternalControllerFactory> slot{nullptr};
  return slot;
}

}  // namespace

std::unique_ptr<Controller> make_external_controller(const ExternalControllerParams& params,
                                                     std::unique_ptr<ControllerLink> link,
                                                     std::ostream& log) {
  return std::make_unique<ExternalController>(params, std::move(link), log);
}

void set_external_controller_factory(ExternalControllerFactory factory) {
  factory_slot().store(factory);
}

ExternalControllerFactory external_controller_factory() {
  return factory_slot().load();
}

}  // namespace duav
