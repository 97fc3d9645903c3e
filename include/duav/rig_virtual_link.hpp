#pragma once
// The in-memory transport (one concept): RigLink's bytes go straight into an EmulatedRig, and
// come back from it, on a virtual clock. The device runs only when the host waits: a read or a
// wait up to a deadline advances the emulator to it (or to its next reply), so that a whole
// RigProcess flight (handshake, arming, the run, the descent, every failsafe) runs without
// threads or sleeps, deterministically, and tests can count its ticks exactly.

#include <cstdint>
#include <string>
#include <vector>

#include "duav/rig_transport.hpp"

namespace duav {

class EmulatedRig;

class VirtualRigLink final : public RigTransport {
 public:
  /// `rig` must outlive this link and have been built with start_ns = `start_ns`, where the
  /// virtual clock starts.
  explicit VirtualRigLink(EmulatedRig& rig, std::int64_t start_ns = 0,
                          std::string name = "emulated rig");

  /// Throws SerialError once the emulator's disconnect fault has fired (a hung-up port).
  void write_all(const std::uint8_t* data, std::size_t size, double timeout_s) override;
  /// Advances the emulator event by event until it has delivered bytes or the clock reaches
  /// `deadline_ns`. Throws SerialError ("serial link lost") after the disconnect fault.
  std::size_t read_until(std::uint8_t* buffer, std::size_t capacity,
                         std::int64_t deadline_ns) override;
  std::int64_t now_ns() const override { return now_ns_; }
  /// Advances the emulator to the deadline, reading nothing; wakes exactly on time.
  std::int64_t wait_until(std::int64_t deadline_ns, std::int64_t spin_ns) override;
  const std::string& name() const override { return name_; }

 private:
  EmulatedRig& rig_;
  std::int64_t now_ns_;
  std::string name_;
  std::vector<std::uint8_t> pending_;  ///< delivered by the device, not yet read
};

}  // namespace duav
