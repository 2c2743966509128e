// The all-or-nothing output folder of hsd calibrate; see output_folder.h.
#include "output_folder.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

#include "hsd/identify/report.h"
#include "interrupt.h"

namespace hsd::app {
namespace {

namespace fs = std::filesystem;

// Folders a run may replace: empty ones and those hsd calibrate wrote (its
// report.json is written after the first stage and names the tool).
bool Replaceable(const fs::path& dir) {
  std::error_code ec;
  if (fs::is_empty(dir, ec) && !ec) return true;
  std::ifstream in(dir / "report.json");
  if (!in) return false;
  const nlohmann::json j =
      nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
  return j.is_object() && j.contains("tool") && j["tool"] == "hsd calibrate";
}

bool Inside(const fs::path& inner, const fs::path& outer) {
  std::error_code ec;
  const fs::path i = fs::weakly_canonical(inner, ec);
  if (ec) return false;
  const fs::path o = fs::weakly_canonical(outer, ec);
  if (ec) return false;
  return std::mismatch(o.begin(), o.end(), i.begin(), i.end()).first == o.end();
}

std::string ReadLock(int fd) {
  char buf[256];
  const ssize_t n = ::pread(fd, buf, sizeof buf - 1, 0);
  return n > 0 ? std::string(buf, static_cast<std::size_t>(n)) : "";
}

// "PID START" of a lock file's content as "PID 1234, started ...".
std::string Holder(const std::string& content) {
  std::istringstream in(content);
  long pid = 0;
  std::string started;
  if (!(in >> pid) || pid <= 0) return "PID not yet recorded";
  in >> started;
  return "PID " + std::to_string(pid) +
         (started.empty() ? "" : ", started " + started);
}

// Removes a folder tree, retrying: a writer stopped mid-way may have added
// an entry while the tree was walked.
void RemoveTree(const fs::path& dir) {
  std::error_code ec;
  for (int attempt = 0; attempt < 5; ++attempt) {
    fs::remove_all(dir, ec);
    if (!ec || !fs::exists(dir)) return;
  }
}

}  // namespace

StagedOutputFolder::StagedOutputFolder(
    const std::string& out, const std::function<void(const std::string&)>& warn)
    : display_(out) {
  fs::path p = fs::absolute(out).lexically_normal();
  if (p.filename().empty()) p = p.parent_path();  // a trailing slash
  std::error_code ec;
  if (p == p.root_path() || Inside(fs::current_path(ec), p)) {
    throw std::invalid_argument(
        "--out '" + out +
        "' is the current folder or holds it; hsd calibrate replaces its "
        "--out folder as a whole, so name a folder of its own");
  }
  out_ = p;
  const std::string name = p.filename().string();
  prev_ = p.parent_path() / (name + ".prev");
  lock_ = p.parent_path() / (name + ".lock");
  if (fs::exists(out_, ec) && !fs::is_directory(out_, ec)) {
    throw std::invalid_argument("--out '" + out +
                                "' exists and is not a folder");
  }
  fs::create_directories(out_.parent_path(), ec);
  if (ec) {
    throw std::invalid_argument(
        "--out '" + out + "': cannot create the folder (" + ec.message() + ")");
  }
  Lock(warn);
  try {
    // Checked under the lock: a running calibrate may be swapping them.
    for (const fs::path& dir : {out_, prev_}) {
      if (fs::exists(dir, ec) && !Replaceable(dir)) {
        throw std::invalid_argument(
            "--out '" + out + "': '" + dir.string() +
            "' is not a folder hsd calibrate wrote (no report.json of hsd "
            "calibrate in it); calibrate replaces its --out folder as a "
            "whole and keeps the previous one as NAME.prev, so name a new or "
            "empty folder, or move that one away");
      }
    }
    had_previous_ = fs::exists(out_, ec);
    RemoveStaleStaging(warn);
    staging_ = p.parent_path() /
               ("." + name + ".incomplete." + std::to_string(::getpid()));
    RemoveTree(staging_);
    fs::create_directory(staging_, ec);
    if (ec) {
      throw std::invalid_argument(
          "--out '" + out + "': cannot create the staging folder '" +
          staging_.string() + "' (" + ec.message() + ")");
    }
  } catch (...) {
    Release();
    throw;
  }
}

StagedOutputFolder::~StagedOutputFolder() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!committed_ && !abandoned_ && !staging_.empty()) RemoveTree(staging_);
  Release();
}

void StagedOutputFolder::Release() {
  if (lock_fd_ >= 0) {
    // Removed before it is released: a run waiting on this file notices
    // that it is gone and takes a new one.
    ::unlink(lock_.c_str());
    ::close(lock_fd_);
    lock_fd_ = -1;
  }
}

void StagedOutputFolder::Lock(
    const std::function<void(const std::string&)>& warn) {
  for (;;) {
    const int fd = ::open(lock_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0) {
      throw std::invalid_argument(
          "--out '" + display_ + "': cannot create the lock file '" +
          lock_.string() + "': " + std::strerror(errno));
    }
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      const int err = errno;
      const std::string holder = ReadLock(fd);
      ::close(fd);
      if (err == EWOULDBLOCK) {
        throw std::invalid_argument(
            "--out '" + display_ + "' is in use by another hsd calibrate (" +
            Holder(holder) + "; lock file '" + lock_.string() + "')");
      }
      throw std::invalid_argument("--out '" + display_ + "': cannot lock '" +
                                  lock_.string() + "': " + std::strerror(err));
    }
    struct stat held {};
    struct stat named {};
    if (::fstat(fd, &held) == 0 && ::stat(lock_.c_str(), &named) == 0 &&
        held.st_ino == named.st_ino && held.st_dev == named.st_dev) {
      lock_fd_ = fd;
      break;
    }
    ::close(fd);  // removed by a run that just ended: take a new one
  }
  // Content in an unlocked file is a run's that ended without its cleanup.
  const std::string stale = ReadLock(lock_fd_);
  if (!stale.empty()) {
    warn("took over the lock file '" + lock_.string() + "' of a run that " +
         "ended without finishing (" + Holder(stale) + ")");
  }
  const std::string mine = std::to_string(::getpid()) + " " + UtcNow() + "\n";
  if (::ftruncate(lock_fd_, 0) != 0 ||
      ::pwrite(lock_fd_, mine.data(), mine.size(), 0) !=
          static_cast<ssize_t>(mine.size())) {
    throw std::invalid_argument("--out '" + display_ + "': cannot write '" +
                                lock_.string() + "': " + std::strerror(errno));
  }
}

// Under the lock every other staging folder of this --out is a dead run's.
void StagedOutputFolder::RemoveStaleStaging(
    const std::function<void(const std::string&)>& warn) {
  const std::string prefix = "." + out_.filename().string() + ".incomplete.";
  std::error_code ec;
  std::vector<fs::path> stale;
  for (const auto& e : fs::directory_iterator(out_.parent_path(), ec)) {
    const std::string n = e.path().filename().string();
    if (n.rfind(prefix, 0) == 0) stale.push_back(e.path());
  }
  for (const fs::path& s : stale) {
    RemoveTree(s);
    warn("removed '" + s.string() +
         "', the incomplete folder of a run that ended without finishing "
         "(PID " +
         s.filename().string().substr(prefix.size()) + ")");
  }
}

bool StagedOutputFolder::Contains(const std::string& path) const {
  return Inside(path, out_) || Inside(path, prev_);
}

void StagedOutputFolder::Commit() {
  std::unique_lock<std::mutex> lock(mutex_);
  if (abandoned_ || Interrupted()) {
    lock.unlock();
    WaitIfInterrupted();
  }
  std::error_code ec;
  bool moved = false;
  if (fs::exists(out_, ec)) {
    if (fs::is_empty(out_, ec)) {
      fs::remove(out_, ec);
    } else {
      fs::remove_all(prev_, ec);
      if (std::rename(out_.c_str(), prev_.c_str()) != 0) {
        throw std::runtime_error("cannot move the previous '" + display_ +
                                 "' to '" + prev_.string() +
                                 "': " + std::strerror(errno));
      }
      moved = true;
    }
  }
  if (std::rename(staging_.c_str(), out_.c_str()) != 0) {
    const int err = errno;
    if (moved) std::rename(prev_.c_str(), out_.c_str());
    throw std::runtime_error("cannot move '" + staging_.string() + "' to '" +
                             display_ + "': " + std::strerror(err));
  }
  committed_ = true;
}

std::string StagedOutputFolder::Abandon() {
  std::lock_guard<std::mutex> lock(mutex_);
  abandoned_ = true;
  if (lock_fd_ >= 0) ::unlink(lock_.c_str());
  if (committed_) return "'" + display_ + "' holds this run's outputs";
  RemoveTree(staging_);
  return "'" + display_ +
         (had_previous_ ? "' is unchanged (the previous run's)"
                        : "' was not created") +
         "; this run's staging folder removed";
}

}  // namespace hsd::app
