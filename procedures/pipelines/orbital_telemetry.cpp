#include "procedures/pipelines/orbital_telemetry.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <istream>
#include <map>
#include <ostream>
#include <string>

#include "procedures/pipelines/orbital_fog_axes.hpp"

namespace fogrig::pipelines::orbital {

void Telemetry::reserve(std::size_t n) {
  t_s.reserve(n);
  omega_rads.reserve(n);
  st_q.reserve(n);
  st_valid.reserve(n);
}

void Telemetry::push(double t, const core::Vec3& w, const core::Quat& q, bool valid) {
  t_s.push_back(t);
  omega_rads.push_back(w);
  st_q.push_back(q);
  st_valid.push_back(valid ? 1 : 0);
}

void Telemetry::validate() const {
  const std::size_t n = t_s.size();
  if (omega_rads.size() != n || st_q.size() != n || st_valid.size() != n)
    throw std::invalid_argument("telemetry: columns have different lengths");
  if (n < 2) throw std::invalid_argument("telemetry: fewer than 2 samples");
  bool any = false;
  for (std::size_t i = 0; i < n; ++i) {
    if (i > 0 && !(t_s[i] > t_s[i - 1]))
      throw std::invalid_argument("telemetry: t_s not increasing at sample " + std::to_string(i));
    if (st_valid[i]) any = true;
  }
  if (!any) throw std::invalid_argument("telemetry: no valid star-tracker sample (st_valid all 0)");
}

namespace {

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : line) {
    if (c == ',') {
      out.push_back(cur);
      cur.clear();
    } else if (c != '\r' && c != ' ' && c != '\t') {
      cur.push_back(c);
    }
  }
  out.push_back(cur);
  return out;
}

double number(const std::string& s, std::size_t line, const std::string& col) {
  double v = 0.0;
  const auto* b = s.data();
  const auto* e = s.data() + s.size();
  auto r = std::from_chars(b, e, v);
  if (s.empty() || r.ec != std::errc() || r.ptr != e || !std::isfinite(v))
    throw TelemetryFormatError("telemetry line " + std::to_string(line) + ": column '" + col +
                               "' is not a number: '" + s + "'");
  return v;
}

}  // namespace

Telemetry read_telemetry_csv(std::istream& in) {
  std::string line;
  std::size_t lineno = 0;
  std::map<std::string, std::size_t> idx;
  while (std::getline(in, line)) {
    ++lineno;
    if (line.empty() || line[0] == '#') continue;
    const auto cols = split(line);
    for (std::size_t i = 0; i < cols.size(); ++i) idx[cols[i]] = i;
    break;
  }
  if (idx.empty()) throw TelemetryFormatError("telemetry: no header row");
  auto need = [&](const std::string& c) {
    auto it = idx.find(c);
    if (it == idx.end()) throw TelemetryFormatError("telemetry header: missing column '" + c + "'");
    return it->second;
  };
  const bool raw = idx.count("g1_rads") != 0;
  std::vector<std::size_t> rate_cols;
  std::vector<std::string> rate_names =
      raw ? std::vector<std::string>{"g1_rads", "g2_rads", "g3_rads", "g4_rads"}
          : std::vector<std::string>{"wx_rads", "wy_rads", "wz_rads"};
  for (const auto& c : rate_names) rate_cols.push_back(need(c));
  const std::size_t ct = need("t_s"), cv = need("st_valid");
  const std::size_t cq[4] = {need("q0"), need("q1"), need("q2"), need("q3")};
  const Mat34 pinv = fog_pinv(fog_axes());

  Telemetry tm;
  while (std::getline(in, line)) {
    ++lineno;
    if (line.empty() || line[0] == '#' || line == "\r") continue;
    const auto cols = split(line);
    auto get = [&](std::size_t c, const std::string& name) -> const std::string& {
      if (c >= cols.size())
        throw TelemetryFormatError("telemetry line " + std::to_string(lineno) + ": missing column '" + name +
                                   "'");
      return cols[c];
    };
    const double t = number(get(ct, "t_s"), lineno, "t_s");
    core::Vec3 w;
    if (raw) {
      Vec4 g;
      for (int j = 0; j < 4; ++j)
        g(j) = number(get(rate_cols[static_cast<std::size_t>(j)], rate_names[static_cast<std::size_t>(j)]),
                      lineno, rate_names[static_cast<std::size_t>(j)]);
      w = pinv * g;
    } else {
      for (int k = 0; k < 3; ++k)
        w(k) = number(get(rate_cols[static_cast<std::size_t>(k)], rate_names[static_cast<std::size_t>(k)]),
                      lineno, rate_names[static_cast<std::size_t>(k)]);
    }
    const double vflag = number(get(cv, "st_valid"), lineno, "st_valid");
    if (vflag != 0.0 && vflag != 1.0)
      throw TelemetryFormatError("telemetry line " + std::to_string(lineno) + ": st_valid must be 0 or 1");
    core::Quat q = core::Quat::Identity();
    bool valid = vflag == 1.0;
    if (valid) {
      static const char* qn[4] = {"q0", "q1", "q2", "q3"};
      double v[4];
      for (int k = 0; k < 4; ++k) v[k] = number(get(cq[k], qn[k]), lineno, qn[k]);
      q = core::Quat(v[0], v[1], v[2], v[3]);
      const double norm = q.norm();
      if (std::abs(norm - 1.0) > 1e-3)
        throw TelemetryFormatError("telemetry line " + std::to_string(lineno) +
                                   ": quaternion q0..q3 is not unit (|q| = " + std::to_string(norm) + ")");
      q.normalize();
    }
    tm.push(t, w, q, valid);
  }
  try {
    tm.validate();
  } catch (const std::invalid_argument& e) {
    throw TelemetryFormatError(e.what());
  }
  return tm;
}

void write_telemetry_csv(std::ostream& out, const Telemetry& tm) {
  out << "t_s,wx_rads,wy_rads,wz_rads,q0,q1,q2,q3,st_valid\n";
  char buf[512];
  for (std::size_t i = 0; i < tm.size(); ++i) {
    const auto& w = tm.omega_rads[i];
    if (tm.st_valid[i]) {
      const auto& q = tm.st_q[i];
      std::snprintf(buf, sizeof buf, "%.6f,%.12e,%.12e,%.12e,%.15f,%.15f,%.15f,%.15f,1\n", tm.t_s[i], w.x(),
                    w.y(), w.z(), q.w(), q.x(), q.y(), q.z());
    } else {
      std::snprintf(buf, sizeof buf, "%.6f,%.12e,%.12e,%.12e,,,,,0\n", tm.t_s[i], w.x(), w.y(), w.z());
    }
    out << buf;
  }
}

}  // namespace fogrig::pipelines::orbital
