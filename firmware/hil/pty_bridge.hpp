#pragma once
// UART0 of the simulated board <-> a pseudo-terminal, for duav_run --hw.
//
// simavr's own uart_pty part would do the same, but in Debian's 1.6 it runs a thread of its own
// that polls with a 500 us select() timeout and hands bytes over in a 1 ms simulated-time timer,
// always names its link /tmp/simavr-uart0 (two harnesses replace each other's), prints to
// stdout, and uart_pty_stop() can hang in pthread_join. This bridge runs in the harness's loop
// between simulation slices instead: no thread, no fixed path, and the latency of one slice.

#include <cstdint>
#include <string>

#include "board.hpp"

namespace duav::hil {

struct BridgeStats {
  std::int64_t bytes_to_device = 0;
  std::int64_t bytes_from_device = 0;
  /// Device output while no host had the terminal open: a UART talks to no one then, and
  /// holding it would hand the next host stale frames.
  std::int64_t bytes_unheard = 0;
  std::int64_t host_opens = 0;  ///< times a host opened the terminal
};

class PtyBridge {
 public:
  /// Opens a pseudo-terminal pair (raw, 8 bit). `link_path`, if not empty, becomes a symlink to
  /// the terminal (replacing what was there) and is removed again by the destructor.
  PtyBridge(SimulatedBoard& board, const std::string& link_path);
  ~PtyBridge();
  PtyBridge(const PtyBridge&) = delete;
  PtyBridge& operator=(const PtyBridge&) = delete;

  /// The terminal a host opens (/dev/pts/N).
  const std::string& device_path() const { return device_path_; }
  /// Moves what the host wrote to the board and what the firmware sent to the host.
  void pump();
  bool host_connected() const { return host_connected_; }
  const BridgeStats& stats() const { return stats_; }

 private:
  SimulatedBoard& board_;
  int master_ = -1;
  std::string device_path_;
  std::string link_path_;
  bool host_connected_ = false;
  BridgeStats stats_;
};

}  // namespace duav::hil
