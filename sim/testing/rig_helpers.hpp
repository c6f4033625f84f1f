// Test support for the virtual rig's tests (tests only, target fogrig::sim_testing): the rig's
// options with every TCP endpoint on a free port, and a bounded wait for a condition.
#pragma once

#include <chrono>
#include <string>
#include <thread>
#include <utility>

#include "sim/virtual_rig.hpp"

namespace fogrig::sim::testing {

// The turntable, chamber and control endpoints on free ports (tests run beside each other's
// leftovers); record_path as VirtualRigOptions::record_path.
inline VirtualRigOptions free_ports(std::string record_path = "") {
  VirtualRigOptions o;
  o.record_path = std::move(record_path);
  o.free_ports = true;
  return o;
}

// Polls f every 2 ms until it is true or `timeout` has passed; then f's last answer.
template <class F>
bool eventually(F f, std::chrono::milliseconds timeout = std::chrono::seconds(10)) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    if (f()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return f();
}

}  // namespace fogrig::sim::testing
