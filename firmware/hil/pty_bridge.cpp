// See pty_bridge.hpp.
#include "pty_bridge.hpp"

#include <fcntl.h>
#include <poll.h>
#include <pty.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <system_error>

namespace duav::hil {

namespace {
[[noreturn]] void fail(const std::string& what) {
  throw std::system_error(errno, std::generic_category(), what);
}
}  // namespace

PtyBridge::PtyBridge(SimulatedBoard& board, const std::string& link_path)
    : board_(board), link_path_(link_path) {
  int slave = -1;
  char name[256] = {};
  if (openpty(&master_, &slave, name, nullptr, nullptr) != 0) fail("openpty");
  // Raw 8N1 both ways, so no byte of a binary frame is translated or eaten; the host sets its
  // own modes again when it opens the terminal.
  termios tio{};
  if (tcgetattr(slave, &tio) != 0) fail("tcgetattr");
  cfmakeraw(&tio);
  if (tcsetattr(slave, TCSANOW, &tio) != 0) fail("tcsetattr");
  // Closing our slave descriptor lets poll() report POLLHUP on the master while no host has the
  // terminal open; the terminal itself stays until the master is closed.
  close(slave);
  const int fl = fcntl(master_, F_GETFL);
  if (fl < 0 || fcntl(master_, F_SETFL, fl | O_NONBLOCK) != 0) fail("fcntl O_NONBLOCK");
  device_path_ = name;
  if (!link_path_.empty()) {
    unlink(link_path_.c_str());
    if (symlink(device_path_.c_str(), link_path_.c_str()) != 0) fail("symlink " + link_path_);
  }
}

PtyBridge::~PtyBridge() {
  if (!link_path_.empty()) unlink(link_path_.c_str());
  if (master_ >= 0) close(master_);
}

void PtyBridge::pump() {
  pollfd p{master_, POLLIN, 0};
  const int ready = poll(&p, 1, 0);
  if (ready < 0 && errno != EINTR) fail("poll on the pty");
  const bool connected = ready >= 0 && (p.revents & POLLHUP) == 0;
  if (connected && !host_connected_) ++stats_.host_opens;
  host_connected_ = connected;

  if (connected && (p.revents & POLLIN) != 0) {
    std::uint8_t buffer[512];
    for (;;) {
      const ssize_t n = read(master_, buffer, sizeof buffer);
      if (n > 0) {
        board_.host_write(buffer, static_cast<std::size_t>(n));
        stats_.bytes_to_device += n;
        continue;
      }
      if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EIO && errno != EINTR) {
        fail("read from the pty");
      }
      break;
    }
  }

  const std::vector<std::uint8_t> out = board_.host_read();
  if (out.empty()) return;
  if (!connected) {
    stats_.bytes_unheard += static_cast<std::int64_t>(out.size());
    return;
  }
  std::size_t done = 0;
  while (done < out.size()) {
    const ssize_t n = write(master_, out.data() + done, out.size() - done);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    // The host stopped reading and the terminal's buffer (4 KiB) is full: the bytes are lost,
    // as they would be on a USB bridge whose host does not drain it.
    break;
  }
  stats_.bytes_from_device += static_cast<std::int64_t>(done);
  stats_.bytes_unheard += static_cast<std::int64_t>(out.size() - done);
}

}  // namespace duav::hil
