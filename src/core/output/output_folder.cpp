#include "duav/output_folder.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <system_error>

#include "duav/error.hpp"

namespace duav {

namespace fs = std::filesystem;

const std::vector<std::string>& run_output_files() {
  static const std::vector<std::string> files = {"summary.json", "timeseries.csv", "run.lcmlog"};
  return files;
}

namespace {

[[noreturn]] void fail(const std::string& dir, const std::string& message) {
  throw ConfigError(dir, "", 0, message);
}

/// What an earlier run left in the folder, and whether it is kept.
struct EarlierRecord {
  std::vector<std::string> files;  ///< the run_output_files() present
  bool keep = false;
  std::string id;  ///< its run id, or a stamp when it has none
};

/// A folder name from a run id (which comes from a file, so trusted for nothing).
std::string safe_name(const std::string& id) {
  std::string out;
  for (const char c : id.substr(0, 120)) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '-' || c == '_' || c == '.' || c == '+';
    out += ok ? c : '_';
  }
  if (out.empty() || out.find_first_not_of('.') == std::string::npos) out = "record";
  return out;
}

/// "unfinished-<UTC stamp of the newest file>" for a record without a run id.
std::string stamp_id(const fs::path& dir, const std::vector<std::string>& files) {
  fs::file_time_type newest = fs::file_time_type::min();
  for (const auto& f : files) {
    std::error_code ec;
    const auto t = fs::last_write_time(dir / f, ec);
    if (!ec && t > newest) newest = t;
  }
  // file_time_type's clock has no portable to_time_t in C++17; shift by the two clocks' now.
  const auto system_now = std::chrono::system_clock::now();
  const auto file_now = fs::file_time_type::clock::now();
  const auto when = system_now + std::chrono::duration_cast<std::chrono::system_clock::duration>(
                                     newest - file_now);
  const std::time_t secs = std::chrono::system_clock::to_time_t(when);
  std::tm tm{};
  gmtime_r(&secs, &tm);
  char buf[40];
  std::strftime(buf, sizeof buf, "unfinished-%Y%m%dT%H%M%SZ", &tm);
  return buf;
}

EarlierRecord inspect(const fs::path& dir) {
  EarlierRecord r;
  for (const auto& f : run_output_files()) {
    std::error_code ec;
    if (fs::symlink_status(dir / f, ec).type() != fs::file_type::not_found && !ec) {
      r.files.push_back(f);
    }
  }
  if (r.files.empty()) return r;
  r.keep = true;  // unless summary.json proves the record can be recreated or is empty
  std::ifstream in(dir / "summary.json");
  if (in) {
    try {
      const nlohmann::json j = nlohmann::json::parse(in);
      if (j.is_object()) {
        if (j.contains("run_id") && j["run_id"].is_string()) r.id = j["run_id"].get<std::string>();
        const bool simulated = j.contains("process") && j["process"] == "simulation";
        const bool no_tick = j.contains("ticks") && j["ticks"].is_number() && j["ticks"] == 0;
        r.keep = !(simulated || no_tick);
      }
    } catch (const nlohmann::json::exception&) {
      r.id.clear();  // a torn or foreign summary.json: keep everything
    }
  }
  r.id = r.id.empty() ? stamp_id(dir, r.files) : safe_name(r.id);
  return r;
}

/// Removes or moves aside what inspect() found; returns where it was moved ("" if removed).
std::string clear(const std::string& dir_text, const EarlierRecord& r) {
  const fs::path dir(dir_text);
  std::error_code ec;
  if (!r.keep) {
    for (const auto& f : r.files) {
      if (!fs::remove(dir / f, ec) && ec) {
        fail(dir_text, "cannot remove the earlier run's " + f + ": " + ec.message());
      }
    }
    return "";
  }
  const fs::path previous = dir / kPreviousRunsFolder;
  fs::path target = previous / r.id;
  for (int n = 2; fs::symlink_status(target, ec).type() != fs::file_type::not_found; ++n) {
    target = previous / (r.id + "-" + std::to_string(n));
  }
  fs::create_directories(target, ec);
  if (ec) {
    fail(dir_text,
         "cannot create " + target.string() + " for the earlier run's record: " + ec.message());
  }
  for (const auto& f : r.files) {
    fs::rename(dir / f, target / f, ec);
    if (ec) {
      fail(dir_text,
           "cannot move the earlier run's " + f + " into " + target.string() + ": " + ec.message());
    }
  }
  return target.string();
}

}  // namespace

OutputFolder OutputFolder::claim(const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) {
    fail(dir, "cannot create the output folder" + (ec ? ": " + ec.message() : std::string()));
  }
  const std::string lock_path = (fs::path(dir) / kOutputLockFile).string();
  const int fd = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) fail(dir, "cannot create the lock file " + lock_path + ": " + std::strerror(errno));
  OutputFolder folder(dir, fd);  // closes the descriptor on every throw below
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    if (err != EWOULDBLOCK) fail(dir, "cannot lock " + lock_path + ": " + std::strerror(err));
    std::ifstream in(lock_path);
    std::string holder;
    std::getline(in, holder);
    fail(dir, "is in use by another run (" + (holder.empty() ? "pid unknown" : holder) +
                  "); wait for it to end or give another --output");
  }
  // The lock is ours: name the holder for a run that is refused.
  const std::string text = "pid " + std::to_string(::getpid()) + "\n";
  if (::ftruncate(fd, 0) != 0 ||
      ::pwrite(fd, text.data(), text.size(), 0) != static_cast<ssize_t>(text.size())) {
    fail(dir, "cannot write the lock file " + lock_path + ": " + std::strerror(errno));
  }
  folder.moved_to_ = clear(dir, inspect(dir));
  return folder;
}

OutputFolder::OutputFolder(OutputFolder&& other) noexcept
    : dir_(std::move(other.dir_)), lock_fd_(other.lock_fd_), moved_to_(std::move(other.moved_to_)) {
  other.lock_fd_ = -1;
}

OutputFolder::~OutputFolder() {
  if (lock_fd_ >= 0) ::close(lock_fd_);  // releases the flock
}

}  // namespace duav
