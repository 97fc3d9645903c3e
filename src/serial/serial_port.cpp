// A raw termios serial port with deadline-based, non-blocking I/O.
#include <fcntl.h>
#include <limits.h>
#include <poll.h>
#include <sys/file.h>
#include <sys/ioctl.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <string>
#include <utility>

#include "duav/error.hpp"
#include "duav/pacer.hpp"
#include "duav/serial_port.hpp"

namespace duav {

namespace {

const std::pair<int, speed_t> kSpeeds[] = {
    {9600, B9600},     {19200, B19200},     {38400, B38400},     {57600, B57600},
    {115200, B115200}, {230400, B230400},   {460800, B460800},   {500000, B500000},
    {921600, B921600}, {1000000, B1000000}, {2000000, B2000000},
};

std::string errno_text(int err) {
  return std::strerror(err);
}

timespec to_timespec(std::int64_t ns) {
  timespec ts{};
  if (ns < 0) ns = 0;
  ts.tv_sec = static_cast<time_t>(ns / 1000000000);
  ts.tv_nsec = static_cast<long>(ns % 1000000000);
  return ts;
}

}  // namespace

std::string DeviceLock::lock_file_for(const std::string& device_path) {
  // The resolved path, so that a symlink (duav_emulator --link) and its target share one lock.
  char resolved[PATH_MAX];
  std::string name = ::realpath(device_path.c_str(), resolved) ? resolved : device_path;
  for (char& c : name) {
    if (c == '/') c = '_';
  }
  const char* dir = ::access("/run/lock", W_OK | X_OK) == 0 ? "/run/lock" : "/tmp";
  return std::string(dir) + "/duav-" + name + ".lock";
}

DeviceLock::DeviceLock(const std::string& device_path) : path_(lock_file_for(device_path)) {
  fd_ = ::open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW, 0644);
  if (fd_ < 0) throw SerialError("cannot open the lock file " + path_ + ": " + errno_text(errno));
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    char text[64] = {0};
    const ssize_t n = ::pread(fd_, text, sizeof text - 1, 0);
    ::close(fd_);
    fd_ = -1;
    if (err != EWOULDBLOCK) throw SerialError("cannot lock " + path_ + ": " + errno_text(err));
    std::string owner = n > 0 ? std::string(text, static_cast<std::size_t>(n)) : "";
    while (!owner.empty() && (owner.back() == '\n' || owner.back() == ' ')) owner.pop_back();
    throw SerialError(device_path + " is in use by another pilot (" +
                      (owner.empty() ? std::string("pid unknown") : owner) + ", lock file " +
                      path_ + "); one pilot per device: wait for it to land, or stop it");
  }
  const std::string owner = "duav_run pid " + std::to_string(::getpid()) + "\n";
  if (::ftruncate(fd_, 0) != 0 ||
      ::pwrite(fd_, owner.data(), owner.size(), 0) != static_cast<ssize_t>(owner.size())) {
    const int err = errno;
    ::close(fd_);
    fd_ = -1;
    throw SerialError("cannot write the lock file " + path_ + ": " + errno_text(err));
  }
}

DeviceLock::~DeviceLock() {
  // Closing releases the lock; the file stays (unlinking it would race with a waiting pilot).
  if (fd_ >= 0) ::close(fd_);
}

std::vector<int> SerialPort::supported_bauds() {
  std::vector<int> out;
  for (const auto& [baud, speed] : kSpeeds) out.push_back(baud);
  return out;
}

SerialPort::SerialPort(const std::string& path, int baud) : path_(path), baud_(baud), lock_(path) {
  speed_t speed = 0;
  bool known = false;
  for (const auto& [b, s] : kSpeeds) {
    if (b == baud) {
      speed = s;
      known = true;
    }
  }
  if (!known) {
    std::string list;
    for (int b : supported_bauds()) list += (list.empty() ? "" : ", ") + std::to_string(b);
    throw SerialError("unsupported baud rate " + std::to_string(baud) + " (supported: " + list +
                      ")");
  }
  fd_ = ::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd_ < 0) throw SerialError("cannot open " + path + ": " + errno_text(errno));
  auto fail = [&](const std::string& what) {
    const int err = errno;
    ::close(fd_);
    fd_ = -1;
    throw SerialError(path + ": " + what + ": " + errno_text(err));
  };
  if (!::isatty(fd_)) {
    ::close(fd_);
    fd_ = -1;
    throw SerialError(path + " is not a serial device (not a tty)");
  }
  // Exclusive: a second duav_run on the same rig would interleave commands with ours. TIOCEXCL
  // stops other openers without CAP_SYS_ADMIN; the flock on the device itself also stops a
  // pilot whose lock file lives elsewhere (another /run/lock), root included.
  if (::ioctl(fd_, TIOCEXCL) != 0 && errno != ENOTTY) fail("TIOCEXCL");
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    if (errno == EWOULDBLOCK) {
      ::close(fd_);
      fd_ = -1;
      throw SerialError(path +
                        " is in use by another pilot (the device is flock-ed by another "
                        "process; lock file " +
                        lock_.path() + ")");
    }
    fail("flock");
  }
  termios tio{};
  if (::tcgetattr(fd_, &tio) != 0) fail("tcgetattr");
  ::cfmakeraw(&tio);
  tio.c_cflag |= CLOCAL | CREAD;
  tio.c_cflag &= ~static_cast<tcflag_t>(CSTOPB | CRTSCTS | PARENB);
  tio.c_cflag = (tio.c_cflag & ~static_cast<tcflag_t>(CSIZE)) | CS8;
  tio.c_iflag &= ~static_cast<tcflag_t>(IXON | IXOFF | IXANY);
  tio.c_cc[VMIN] = 0;
  tio.c_cc[VTIME] = 0;
  if (::cfsetispeed(&tio, speed) != 0 || ::cfsetospeed(&tio, speed) != 0) fail("cfsetspeed");
  if (::tcsetattr(fd_, TCSANOW, &tio) != 0) fail("tcsetattr");
  flush_input();
}

SerialPort::~SerialPort() {
  if (fd_ >= 0) ::close(fd_);
}

void SerialPort::flush_input() {
  ::tcflush(fd_, TCIFLUSH);
}

std::int64_t SerialPort::now_ns() const {
  return monotonic_ns();
}

std::int64_t SerialPort::wait_until(std::int64_t deadline_ns, std::int64_t spin_ns) {
  return wait_until_ns(deadline_ns, spin_ns);
}

void SerialPort::write_all(const std::uint8_t* data, std::size_t size, double timeout_s) {
  const std::int64_t deadline = monotonic_ns() + static_cast<std::int64_t>(timeout_s * 1e9);
  std::size_t done = 0;
  while (done < size) {
    const ssize_t n = ::write(fd_, data + done, size - done);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK) {
      throw SerialError("serial link lost: write to " + path_ + ": " + errno_text(errno));
    }
    const std::int64_t left = deadline - monotonic_ns();
    if (left <= 0) {
      throw SerialError("serial link stalled: " + path_ + " accepted no data for " +
                        std::to_string(timeout_s) + " s");
    }
    pollfd p{fd_, POLLOUT, 0};
    const timespec ts = to_timespec(left);
    if (::ppoll(&p, 1, &ts, nullptr) < 0 && errno != EINTR) {
      throw SerialError("poll on " + path_ + ": " + errno_text(errno));
    }
    if (p.revents & (POLLHUP | POLLERR | POLLNVAL)) {
      throw SerialError("serial link lost: " + path_ + " hung up");
    }
  }
}

std::size_t SerialPort::read_until(std::uint8_t* buffer, std::size_t capacity,
                                   std::int64_t deadline_ns) {
  for (;;) {
    const ssize_t n = ::read(fd_, buffer, capacity);
    if (n > 0) return static_cast<std::size_t>(n);
    // With VMIN = VTIME = 0 a tty returns 0, not EAGAIN, when nothing is there; a hang-up shows
    // as EIO or as POLLHUP below.
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK) {
      throw SerialError("serial link lost: read from " + path_ + ": " + errno_text(errno));
    }
    const std::int64_t left = deadline_ns - monotonic_ns();
    if (left <= 0) return 0;
    pollfd p{fd_, POLLIN, 0};
    const timespec ts = to_timespec(left);
    const int r = ::ppoll(&p, 1, &ts, nullptr);
    if (r < 0 && errno != EINTR) throw SerialError("poll on " + path_ + ": " + errno_text(errno));
    if (r > 0 && (p.revents & (POLLHUP | POLLERR | POLLNVAL))) {
      // A hung-up tty also reports POLLIN; what is still buffered is delivered first.
      const ssize_t rest = ::read(fd_, buffer, capacity);
      if (rest > 0) return static_cast<std::size_t>(rest);
      throw SerialError("serial link lost: " + path_ + " hung up");
    }
  }
}

}  // namespace duav
