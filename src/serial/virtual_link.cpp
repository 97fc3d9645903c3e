// The in-memory transport to an EmulatedRig on a virtual clock (include/duav/rig_virtual_link.hpp).
#include <algorithm>
#include <cstring>

#include "duav/error.hpp"
#include "duav/rig_emulator.hpp"
#include "duav/rig_virtual_link.hpp"

namespace duav {

VirtualRigLink::VirtualRigLink(EmulatedRig& rig, std::int64_t start_ns, std::string name)
    : rig_(rig), now_ns_(start_ns), name_(std::move(name)) {}

void VirtualRigLink::write_all(const std::uint8_t* data, std::size_t size, double /*timeout_s*/) {
  // The words of SerialPort's hang-up, so that the rig's messages read the same either way.
  if (rig_.disconnected()) throw SerialError("serial link lost: write to " + name_ + ": hung up");
  rig_.receive_from_host(data, size, now_ns_);
}

std::size_t VirtualRigLink::read_until(std::uint8_t* buffer, std::size_t capacity,
                                       std::int64_t deadline_ns) {
  for (;;) {
    rig_.advance(now_ns_);
    const std::vector<std::uint8_t> out = rig_.take_output(now_ns_);
    pending_.insert(pending_.end(), out.begin(), out.end());
    if (!pending_.empty()) {
      const std::size_t n = std::min(capacity, pending_.size());
      std::memcpy(buffer, pending_.data(), n);
      pending_.erase(pending_.begin(), pending_.begin() + static_cast<std::ptrdiff_t>(n));
      return n;
    }
    // What a pulled cable leaves: the buffered bytes first, then the hang-up.
    if (rig_.disconnected()) throw SerialError("serial link lost: " + name_ + " hung up");
    if (now_ns_ >= deadline_ns) return 0;
    // The next moment anything can arrive: the device's next event, or the deadline.
    now_ns_ = std::min(deadline_ns, std::max(now_ns_ + 1, rig_.next_event_ns()));
  }
}

std::int64_t VirtualRigLink::wait_until(std::int64_t deadline_ns, std::int64_t /*spin_ns*/) {
  now_ns_ = std::max(now_ns_, deadline_ns);
  rig_.advance(now_ns_);
  return now_ns_;
}

}  // namespace duav
