#pragma once
// The byte stream under RigLink (one concept): what the protocol link needs of whatever carries
// its frames, and the clock its deadlines are on. Behind it: SerialPort (a real tty or a
// pseudo-terminal, CLOCK_MONOTONIC; duav/serial_port.hpp) and VirtualRigLink (an in-memory pair
// to an EmulatedRig on a virtual clock; duav/rig_virtual_link.hpp), so that a whole RigProcess
// flight runs in tests in virtual time, without threads or sleeps.
//
// The clock belongs to the transport because the far end runs only while the host waits: in
// virtual time, waiting for a deadline is what advances the device.

#include <cstddef>
#include <cstdint>
#include <string>

namespace duav {

class RigTransport {
 public:
  virtual ~RigTransport() = default;
  /// Writes everything or throws SerialError (hang-up, I/O error, or no progress for
  /// `timeout_s`).
  virtual void write_all(const std::uint8_t* data, std::size_t size, double timeout_s) = 0;
  /// Waits until `deadline_ns` (on now_ns()'s clock) for input and returns what is there (0 at
  /// the deadline). A deadline in the past only drains. Throws SerialError on hang-up.
  virtual std::size_t read_until(std::uint8_t* buffer, std::size_t capacity,
                                 std::int64_t deadline_ns) = 0;
  /// The clock of every deadline, in ns.
  virtual std::int64_t now_ns() const = 0;
  /// Waits without reading until `deadline_ns`: sleeps, then spins the last `spin_ns`
  /// (duav::wait_until_ns, hardware.spin_wait_us). Returns the clock reading that ended the wait
  /// (>= the deadline; later by the wake-up's lateness).
  virtual std::int64_t wait_until(std::int64_t deadline_ns, std::int64_t spin_ns) = 0;
  /// What the far end is called in messages (the device path).
  virtual const std::string& name() const = 0;
};

}  // namespace duav
