#pragma once
// The serial port (one concept): a raw 8N1 termios port, real tty or pseudo-terminal, as a
// RigTransport on CLOCK_MONOTONIC, and the lock that keeps one pilot per device.

#include <cstdint>
#include <string>
#include <vector>

#include "duav/rig_transport.hpp"

namespace duav {

/// One pilot per device (docs/rig.md, "One pilot"): an exclusive flock on a lock file named
/// after the device (its resolved path), which holds the owner's pid. Taken before the device
/// is even opened, because opening an Arduino's port resets it (DTR). flock is advisory and
/// holds against root too (TIOCEXCL does not: CAP_SYS_ADMIN passes it); the kernel releases it
/// when its holder exits, however it exits, so a lock file is never stale.
class DeviceLock {
 public:
  /// Throws SerialError naming the pid that holds the device.
  explicit DeviceLock(const std::string& device_path);
  ~DeviceLock();
  DeviceLock(const DeviceLock&) = delete;
  DeviceLock& operator=(const DeviceLock&) = delete;
  const std::string& path() const { return path_; }
  /// The lock file of a device: /run/lock/duav-<resolved path, '/' as '_'>.lock, or in /tmp
  /// where /run/lock is not writable.
  static std::string lock_file_for(const std::string& device_path);

 private:
  std::string path_;
  int fd_ = -1;
};

/// A raw 8N1 serial port (termios), non-blocking, with deadline-based reads on CLOCK_MONOTONIC.
class SerialPort final : public RigTransport {
 public:
  /// Takes the device's DeviceLock, then opens and configures `path` (raw mode, `baud`,
  /// exclusive: TIOCEXCL and a flock on the device itself). Throws SerialError.
  SerialPort(const std::string& path, int baud);
  ~SerialPort() override;
  SerialPort(const SerialPort&) = delete;
  SerialPort& operator=(const SerialPort&) = delete;

  void write_all(const std::uint8_t* data, std::size_t size, double timeout_s) override;
  std::size_t read_until(std::uint8_t* buffer, std::size_t capacity,
                         std::int64_t deadline_ns) override;
  /// CLOCK_MONOTONIC (duav::monotonic_ns).
  std::int64_t now_ns() const override;
  /// duav::wait_until_ns: clock_nanosleep to deadline - spin_ns, then polls the clock.
  std::int64_t wait_until(std::int64_t deadline_ns, std::int64_t spin_ns) override;
  const std::string& name() const override { return path_; }
  const std::string& path() const { return path_; }
  int baud() const { return baud_; }

  /// The termios speeds this port accepts.
  static std::vector<int> supported_bauds();

 private:
  /// Discards unread input (stale frames of an earlier session) when the port opens.
  void flush_input();
  std::string path_;
  int baud_;
  DeviceLock lock_;
  int fd_ = -1;
};

}  // namespace duav
