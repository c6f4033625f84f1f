#include "web/audit_cap.hpp"

namespace fogrig::web {

namespace {
constexpr const char* kOtherClients = "(other addresses)";
}  // namespace

bool AuditCap::admit(const std::string& client, Clock::time_point now, std::vector<Suppressed>& ended) {
  std::lock_guard lock(mu_);
  std::string key = client;
  if (!windows_.count(key) && windows_.size() >= opt_.max_clients) {
    sweep_locked(now, ended);  // ended windows make room first
    if (windows_.size() >= opt_.max_clients) key = kOtherClients;
  }
  auto it = windows_.find(key);
  if (it != windows_.end() && now - it->second.start >= opt_.window) {
    if (it->second.suppressed.count > 0) {
      ended.push_back(std::move(it->second.suppressed));
      --pending_;
    }
    windows_.erase(it);
    it = windows_.end();
  }
  if (it == windows_.end()) {
    Window w;
    w.start = now;
    w.suppressed.client = key;
    it = windows_.emplace(key, std::move(w)).first;
  }
  Window& w = it->second;
  if (w.recorded < opt_.per_window) {
    ++w.recorded;
    return true;
  }
  if (w.suppressed.count == 0) {
    w.suppressed.first = now;
    ++pending_;
  }
  ++w.suppressed.count;
  w.suppressed.last = now;
  return false;
}

std::vector<AuditCap::Suppressed> AuditCap::take_ended(Clock::time_point now) {
  std::vector<Suppressed> out;
  if (pending_.load() == 0) return out;  // nothing counted: no lock on the hot path
  std::lock_guard lock(mu_);
  sweep_locked(now, out);
  return out;
}

void AuditCap::sweep_locked(Clock::time_point now, std::vector<Suppressed>& out) {
  for (auto it = windows_.begin(); it != windows_.end();) {
    if (now - it->second.start < opt_.window) {
      ++it;
      continue;
    }
    if (it->second.suppressed.count > 0) {
      out.push_back(std::move(it->second.suppressed));
      --pending_;
    }
    it = windows_.erase(it);
  }
}

std::vector<AuditCap::Suppressed> AuditCap::take_all() {
  std::lock_guard lock(mu_);
  std::vector<Suppressed> out;
  for (auto& [key, w] : windows_)
    if (w.suppressed.count > 0) out.push_back(std::move(w.suppressed));
  windows_.clear();
  pending_ = 0;
  return out;
}

}  // namespace fogrig::web
