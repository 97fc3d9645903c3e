#pragma once
// The LCM transport of controller.type: external (docs/offboard.md): controller_input_t out on
// <channel>, controller_output_t back on <channel>_REPLY, and the controller process duav
// starts for a run (controller.external.command).

#include <memory>
#include <string>
#include <vector>

#include "duav/external_controller.hpp"

namespace duav {

/// The ControllerLink over LCM at `url`. It connects at its first send (the ping, after the
/// process has started: on the rig at real-time priority, which LCM's receive thread and the
/// started program then inherit). `command` (argv, may be empty) is started once the link is
/// listening, with DUAV_CONTROLLER_LCM_URL and DUAV_CONTROLLER_CHANNEL in its environment, and
/// stopped (SIGTERM, then SIGKILL after 2 s, by its pid) when the link is destroyed; a started
/// process that exits makes peer_failure() say so. send() throws duav::Error when the bus cannot
/// be reached or the program cannot be started.
std::unique_ptr<ControllerLink> make_lcm_controller_link(const std::string& url,
                                                         const std::string& channel,
                                                         const std::vector<std::string>& command);

/// A udpm URL of its own for one run: a UDP port no other socket holds, ttl=0.
std::string private_controller_url();

/// Where an external controller with `params` talks: the URL (params.lcm_url; else private when
/// duav starts the controller; else $LCM_DEFAULT_URL or LCM's default) and the channel
/// (params.channel, with a per-run suffix when duav starts the controller).
struct ControllerEndpoint {
  std::string url;
  std::string channel;
};
ControllerEndpoint resolve_controller_endpoint(const ExternalControllerParams& params);

/// Installs the factory through which make_controller() builds controller.type: external over
/// LCM (rejected replies are logged to std::cerr). Idempotent.
void enable_external_controllers();

}  // namespace duav
