#pragma once
// A controller in another process (controller.type: external, docs/offboard.md), in the manner of
// PX4's offboard mode: every tick the loop hands the controller's input to a ControllerLink and
// waits for the reply of that tick. The rules (lockstep or deadline, hold, reject, fault) live
// here, in the core; the transport (LCM, src/telemetry/controller_link.cpp) sits behind the
// ControllerLink interface so that tests drive the rules in virtual time.
//
// Whatever the controller answers, the loop sends it through the one command chain
// (saturation, rate limit, finite check) and the safety limits, as any built-in controller's.

#include <cstdint>
#include <memory>
#include <ostream>
#include <string>
#include <vector>

#include "duav/controller.hpp"

namespace duav {

struct ExternalControllerParams {
  /// kLockstep: each tick waits up to timeout_s for its reply (deterministic, as fast as the
  /// controller); no reply ends the run with an error. kDeadline: the reply must arrive within
  /// deadline_s of the publish (real time); a miss holds the last applied command. kAuto:
  /// kDeadline when the process keeps wall-clock time (the rig), else kLockstep.
  enum class Timing { kAuto, kLockstep, kDeadline };
  /// Program duav starts for each run (argv; empty = attach to a controller started by hand).
  std::vector<std::string> command;
  /// LCM URL; empty: a private udpm URL per run when duav starts the controller, else
  /// $LCM_DEFAULT_URL or LCM's default. udpm URLs always carry ttl=0.
  std::string lcm_url;
  std::string channel = "DUAV_CONTROL";  ///< input channel; replies on channel + "_REPLY"
  Timing timing = Timing::kAuto;
  double timeout_s = 5.0;   ///< lockstep: wait per reply; both: wait for the first contact
  double deadline_s = 0.0;  ///< deadline: reply within this of the publish; 0 = half a period
  /// Consecutive ticks without a valid reply that hold the last applied command; one more ends
  /// the run in the failsafe landing.
  int hold_ticks = 10;
  /// Replies with |tau_u| above this are rejected as out of range: a guard against garbage, not
  /// saturation (the config reader's default is 100 (pwm_max - pwm_min), docs/offboard.md).
  double max_abs_tau_u_us = 1000.0;
  /// tau_u held while no valid reply has arrived yet (the config reader sets pwm_min - tau_ESC0:
  /// the ESC at its minimum).
  double initial_hold_tau_u_us = 0.0;
};

const char* to_string(ExternalControllerParams::Timing timing);

/// One tick's question to the external controller (controller_input_t).
struct ControllerRequest {
  std::int64_t tick = 0;  ///< -1: the ping before the run
  ControllerInput input;
  double last_tau_u_requested_us = 0.0;
  double last_tau_u_applied_us = 0.0;
};

/// Its answer (controller_output_t).
struct ControllerReply {
  std::int64_t tick = 0;
  double tau_u_us = 0.0;
  ControllerTelemetry telemetry;
};

/// The transport. Times are nanoseconds on the link's clock (CLOCK_MONOTONIC for LCM, a virtual
/// clock in tests).
class ControllerLink {
 public:
  enum class Received {
    kNothing,      ///< the deadline passed without a message
    kReply,        ///< `reply` holds a decoded controller_output_t
    kUndecodable,  ///< a message on the reply channel that is not a controller_output_t
  };
  virtual ~ControllerLink() = default;
  virtual void send(const ControllerRequest& request) = 0;
  /// Waits until deadline_ns for one message on the reply channel.
  virtual Received receive(std::int64_t deadline_ns, ControllerReply& reply) = 0;
  virtual std::int64_t now_ns() const = 0;
  /// Where the controller is expected, for messages ("DUAV_CONTROL on udpm://...").
  virtual std::string describe() const = 0;
  /// Non-empty once the controller is known to be gone (the process duav started has exited):
  /// lockstep then ends the run at once instead of waiting out timeout_s.
  virtual std::string peer_failure() { return {}; }
};

/// The controller of controller.type: external over `link`. Rejected replies are logged to
/// `log` (the first few; all are counted). Timing::kAuto is taken as kLockstep here: the runner
/// resolves it from the process.
std::unique_ptr<Controller> make_external_controller(const ExternalControllerParams& params,
                                                     std::unique_ptr<ControllerLink> link,
                                                     std::ostream& log);

/// Constructs an external controller with its transport (installed by duav::telemetry's
/// enable_external_controllers(): the core has no LCM). make_controller() uses it.
using ExternalControllerFactory = std::unique_ptr<Controller> (*)(const ExternalControllerParams&);
void set_external_controller_factory(ExternalControllerFactory factory);
ExternalControllerFactory external_controller_factory();

}  // namespace duav
