// The host's protocol endpoint: numbering, framing, decoding and latency bookkeeping.
#include <array>

#include "duav/error.hpp"
#include "duav/rig_link.hpp"

namespace duav {

namespace {
constexpr std::size_t kSeqSlots = 4096;  // > any number of unanswered commands in flight
constexpr double kWriteTimeout_s = 0.2;
}  // namespace

std::int64_t LinkCounters::rejected_frames() const {
  return static_cast<std::int64_t>(decoder.cobs_errors) + decoder.short_errors +
         decoder.crc_errors + decoder.version_errors + decoder.type_errors + decoder.length_errors +
         decoder.overflow_errors;
}

RigLink::RigLink(std::unique_ptr<RigTransport> transport)
    : transport_(std::move(transport)), sent_ns_(kSeqSlots, 0), sent_seq_(kSeqSlots, -1) {
  duav_decoder_init(&decoder_);
}

void RigLink::close() {
  transport_.reset();
}

std::uint16_t RigLink::send(duav_message_t msg) {
  if (!transport_) throw SerialError("serial link closed");
  msg.version = DUAV_PROTOCOL_VERSION;
  msg.seq = next_seq_++;
  std::array<std::uint8_t, DUAV_MAX_FRAME_SIZE> frame{};
  const std::uint8_t n = duav_encode_frame(&msg, frame.data(), frame.size());
  if (n == 0) throw SerialError(std::string("cannot encode ") + duav_msg_type_name(msg.type));
  const std::size_t slot = msg.seq % kSeqSlots;
  sent_seq_[slot] = msg.seq;
  sent_ns_[slot] = transport_->now_ns();
  transport_->write_all(frame.data(), n, kWriteTimeout_s);
  ++counters_.frames_sent;
  counters_.bytes_sent += n;
  return msg.seq;
}

void RigLink::on_message(const duav_message_t& msg, std::int64_t rx_ns) {
  ++counters_.frames_received;
  if (have_device_seq_) {
    const auto gap = static_cast<std::uint16_t>(msg.seq - last_device_seq_ - 1u);
    // A gap of more than half the sequence space is a device reset, not 30 000 lost frames.
    if (gap < 0x8000u) counters_.lost_device_frames += gap;
  }
  have_device_seq_ = true;
  last_device_seq_ = msg.seq;

  if (msg.type == DUAV_MSG_ERROR) ++counters_.device_errors;
  if (msg.type != DUAV_MSG_TELEMETRY) return;
  ++counters_.telemetry_received;
  ReceivedTelemetry t;
  t.body = msg.body.telemetry;
  t.seq = msg.seq;
  t.host_rx_ns = rx_ns;
  t.serial = latest_ ? latest_->serial + 1 : 0;
  latest_ = t;
  const std::size_t slot = t.body.ack_seq % kSeqSlots;
  if (sent_seq_[slot] == static_cast<std::int32_t>(t.body.ack_seq)) {
    latencies_ns_.push_back(rx_ns - sent_ns_[slot]);
    sent_seq_[slot] = -1;  // idle telemetry repeats ack_seq; count each command once
    ++counters_.acked_commands;
  }
}

bool RigLink::receive_until(std::int64_t deadline_ns,
                            const std::function<bool(const duav_message_t&)>& done) {
  if (!transport_) throw SerialError("serial link closed");
  std::array<std::uint8_t, 1024> buffer{};
  bool satisfied = false;
  for (;;) {
    const std::size_t n = transport_->read_until(buffer.data(), buffer.size(), deadline_ns);
    if (n == 0) break;
    const std::int64_t rx_ns = transport_->now_ns();
    counters_.bytes_received += static_cast<std::int64_t>(n);
    for (std::size_t i = 0; i < n; ++i) {
      duav_message_t msg{};
      const duav_status_t status = duav_decoder_push(&decoder_, buffer[i], &msg);
      if (status == DUAV_OK) {
        on_message(msg, rx_ns);
        if (done && done(msg)) satisfied = true;
      } else if (status == DUAV_ERR_VERSION) {
        foreign_version_ = msg.version;
      }
    }
    counters_.decoder = decoder_.stats;
    // Consume the whole buffer before returning, so no decoded frame is held back.
    if (satisfied || (transport_->now_ns() >= deadline_ns && n < buffer.size())) break;
  }
  counters_.decoder = decoder_.stats;
  return satisfied;
}

}  // namespace duav
