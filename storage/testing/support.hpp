// Helpers for the storage tests and bench (header-only; not part of the library API).
#pragma once

#include <stdlib.h>

#include <cmath>
#include <filesystem>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>

#include "core/raw_sample.hpp"

namespace fogrig::storage::testing {

// A fresh directory under the system temp dir (`<prefix>-XXXXXX`), removed with its contents on
// destruction. The one temp-dir class of the tests (web/testing uses it too).
class TempDir {
 public:
  explicit TempDir(const std::string& prefix = "fogrig-test") {
    std::string tmpl = (std::filesystem::temp_directory_path() / (prefix + "-XXXXXX")).string();
    if (!mkdtemp(tmpl.data())) throw std::runtime_error("mkdtemp failed");
    path_ = tmpl;
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

// A space-unit stream as the rig sees it at rest: rates = Earth-rate projections + bias + white
// noise (angle random walk arw_deg_rth at rate_hz, LSB 2^-21 °/s), temperatures drifting slowly
// with a little sensor noise (LSB 1/256 °C), 5000 µs time tags with ±1 µs jitter, counter and
// time tag wrapping as on the wire. Deterministic for a seed.
class RealisticStream {
 public:
  explicit RealisticStream(std::uint64_t seed = 1, double arw_deg_rth = 0.005, double rate_hz = 200.0)
      : rng_(seed), rate_hz_(rate_hz) {
    const double lsb_dps = std::ldexp(1.0, -21);
    sigma_ = arw_deg_rth / 60.0 * std::sqrt(rate_hz) / lsb_dps;
    s_.counter = static_cast<std::uint16_t>(rng_() & 0xFFFF);
    s_.time_us = static_cast<std::uint32_t>(0xFFFFFFFFu - 20'000'000u);  // wraps after 20 s
    s_.status = {0x80, 0x80, 0x80, 0x80, 0, 0};
    s_.unit_status = 0x8000;
  }

  core::RawSample next() {
    core::RawSample out = s_;
    const double t = static_cast<double>(s_.index) / rate_hz_;
    // Earth rate (15.04 °/h) projected on four skewed gyros, plus 0.8 °/h bias, in LSB.
    constexpr double kRate[4] = {6710.0, -3203.0, 4150.0, 1502.0};
    for (std::size_t i = 0; i < 4; ++i) {
      out.rate[i] = static_cast<std::int32_t>(std::lround(kRate[i] + 467.0 + sigma_ * gauss_(rng_)));
      const double temp_c =
          25.0 + 0.3 * static_cast<double>(i) + 0.5 * std::sin(2.0 * std::numbers::pi * t / 3600.0);
      out.temp[i] = static_cast<std::int16_t>(std::lround(temp_c * 256.0 + 0.7 * gauss_(rng_)));
    }
    ++s_.index;
    ++s_.counter;
    s_.time_us += static_cast<std::uint32_t>(5000 + static_cast<int>(rng_() % 3) - 1);
    return out;
  }

 private:
  std::mt19937_64 rng_;
  std::normal_distribution<double> gauss_{0.0, 1.0};
  core::RawSample s_{};
  double rate_hz_;
  double sigma_ = 0.0;
};

}  // namespace fogrig::storage::testing
