#pragma once
// The protocol link (one concept): numbers and stamps the host's frames, decodes the device's,
// keeps the newest telemetry and the link's counters, and measures command-to-telemetry
// latency by ack_seq (docs/protocol.md). It speaks over any RigTransport and keeps time on the
// transport's clock.

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <vector>

#include "duav/protocol.h"
#include "duav/rig_transport.hpp"

namespace duav {

/// Everything the link counts; exported to summary.json by RigProcess::counters().
struct LinkCounters {
  std::int64_t frames_sent = 0;
  std::int64_t bytes_sent = 0;
  std::int64_t bytes_received = 0;
  std::int64_t frames_received = 0;
  std::int64_t telemetry_received = 0;
  std::int64_t device_errors = 0;       ///< ERROR frames from the device
  std::int64_t lost_device_frames = 0;  ///< gaps in the device's seq
  std::int64_t acked_commands = 0;      ///< commands whose reply arrived
  duav_decoder_stats_t decoder{};

  /// Frames the decoder rejected (every cause).
  std::int64_t rejected_frames() const;
};

/// The newest telemetry, with when it arrived.
struct ReceivedTelemetry {
  duav_telemetry_t body{};
  std::uint16_t seq = 0;
  std::int64_t host_rx_ns = 0;  ///< the transport's clock when its last byte was read
  std::int64_t serial = 0;      ///< increments with every telemetry received
};

class RigLink {
 public:
  explicit RigLink(std::unique_ptr<RigTransport> transport);

  /// Sends `msg` with the next seq (the version and seq fields are filled in). Returns the seq.
  std::uint16_t send(duav_message_t msg);
  /// Receives until `deadline_ns` (the transport's clock), or until `done` (if given) returns
  /// true for a received message. Returns whether `done` was satisfied.
  bool receive_until(std::int64_t deadline_ns,
                     const std::function<bool(const duav_message_t&)>& done = nullptr);

  const std::optional<ReceivedTelemetry>& latest_telemetry() const { return latest_; }
  /// The version byte of the newest intact frame of another protocol version, if any.
  std::optional<std::uint8_t> foreign_version() const { return foreign_version_; }
  const LinkCounters& counters() const { return counters_; }
  /// Command-to-telemetry latencies (send call to the reply's arrival), in ns.
  const std::vector<std::int64_t>& latencies_ns() const { return latencies_ns_; }
  /// The transport (its clock, its wait); only while open.
  RigTransport& transport() { return *transport_; }
  bool is_open() const { return transport_ != nullptr; }
  /// Closes the transport; the counters stay readable.
  void close();

 private:
  void on_message(const duav_message_t& msg, std::int64_t rx_ns);
  std::unique_ptr<RigTransport> transport_;
  duav_decoder_t decoder_;
  std::uint16_t next_seq_ = 0;
  bool have_device_seq_ = false;
  std::uint16_t last_device_seq_ = 0;
  std::optional<ReceivedTelemetry> latest_;
  std::optional<std::uint8_t> foreign_version_;
  LinkCounters counters_;
  /// Send time by seq (low 12 bits); a slot is cleared once its reply has been matched.
  std::vector<std::int64_t> sent_ns_;
  std::vector<std::int32_t> sent_seq_;
  std::vector<std::int64_t> latencies_ns_;
};

}  // namespace duav
