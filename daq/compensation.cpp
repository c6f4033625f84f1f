#include "daq/compensation.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <stdexcept>
#include <tuple>

#include "core/units.hpp"
#include "daq/fog_frame.hpp"

namespace fogrig::daq {

using nlohmann::json;

namespace {

double number(const json& j, const std::string& key, const std::string& path) {
  if (!j.contains(key)) throw std::invalid_argument("calibration: " + path + key + " is missing");
  if (!j.at(key).is_number()) throw std::invalid_argument("calibration: " + path + key + " is not a number");
  return j.at(key).get<double>();
}

double number_or(const json& j, const std::string& key, const std::string& path, double fallback) {
  return j.contains(key) ? number(j, key, path) : fallback;
}

std::pair<double, double> range(const json& j, const std::string& key, const std::string& path, double lo,
                                double hi) {
  if (!j.contains(key)) return {lo, hi};
  const json& r = j.at(key);
  if (!r.is_array() || r.size() != 2 || !r[0].is_number() || !r[1].is_number() ||
      r[0].get<double>() > r[1].get<double>())
    throw std::invalid_argument("calibration: " + path + key + " must be [min, max]");
  return {r[0].get<double>(), r[1].get<double>()};
}

Eigen::MatrixXd nominal_axes(std::size_t n) {
  Eigen::MatrixXd a(static_cast<Eigen::Index>(n), 3);
  for (std::size_t j = 0; j < n; ++j)
    a.row(static_cast<Eigen::Index>(j)) =
        core::sensitive_axis(static_cast<int>(j % 4) + 1, core::Misalignment{}).transpose();
  return a;
}

}  // namespace

json Calibration::to_json() const {
  json g = json::array();
  for (const auto& c : gyros) {
    json th = nullptr;
    if (c.thermal) {
      json co = json::object();
      for (const auto& t : c.thermal->terms)
        co["c" + std::to_string(t.p) + std::to_string(t.q)] = t.coeff_dph;
      th = {{"reference_temp_c", c.thermal->reference_temp_c}, {"coefficients", co}};
    }
    g.push_back({{"name", c.name},
                 {"bias_dph", c.bias_dph},
                 {"sf_ppm", c.sf_ppm},
                 {"asym_ppm", c.asym_ppm},
                 {"thermal", th}});
  }
  json ax = json::array();
  for (Eigen::Index r = 0; r < axes.rows(); ++r) ax.push_back({axes(r, 0), axes(r, 1), axes(r, 2)});
  auto as = [](double v) { return units::rad_to_arcsec(v); };
  const core::Misalignment& m = misalignment;
  json j{{"format", "fogrig-calibration"},
         {"version", 1},
         {"unit_type", unit_type},
         {"run", run ? json(*run) : json(nullptr)},
         {"created_at", created_at},
         {"rate_hz", rate_hz},
         {"gyros", g},
         {"axes", ax},
         {"misalignment_arcsec",
          {{"d12", as(m.d12)},
           {"d13", as(m.d13)},
           {"d21", as(m.d21)},
           {"d23", as(m.d23)},
           {"d31", as(m.d31)},
           {"d32", as(m.d32)},
           {"d42", as(m.d42)},
           {"d43", as(m.d43)}}},
         {"validity",
          {{"temp_c", {validity.temp_min_c, validity.temp_max_c}},
           {"grad_c_per_min", {validity.grad_min_c_per_min, validity.grad_max_c_per_min}},
           {"rate_dps", validity.max_rate_dps}}}};
  return j;
}

Calibration Calibration::from_json(const json& j) {
  if (!j.is_object()) throw std::invalid_argument("calibration: not a JSON object");
  if (j.value("format", std::string()) != "fogrig-calibration")
    throw std::invalid_argument("calibration: format must be \"fogrig-calibration\"");
  if (number(j, "version", "") != 1.0) throw std::invalid_argument("calibration: version must be 1");
  Calibration c;
  if (j.contains("unit_type")) {
    if (!j["unit_type"].is_string()) throw std::invalid_argument("calibration: unit_type is not a string");
    c.unit_type = j["unit_type"].get<std::string>();
  }
  if (j.contains("run") && !j["run"].is_null()) c.run = static_cast<std::int64_t>(number(j, "run", ""));
  if (j.contains("created_at") && j["created_at"].is_string())
    c.created_at = j["created_at"].get<std::string>();
  c.rate_hz = number_or(j, "rate_hz", "", 200.0);
  if (!j.contains("gyros") || !j["gyros"].is_array() || j["gyros"].empty())
    throw std::invalid_argument("calibration: gyros must be a non-empty array");
  const json& gs = j["gyros"];
  for (std::size_t i = 0; i < gs.size(); ++i) {
    const std::string p = "gyros[" + std::to_string(i) + "].";
    const json& g = gs[i];
    if (!g.is_object())
      throw std::invalid_argument("calibration: " + p.substr(0, p.size() - 1) + " is not an object");
    GyroCalibration gc;
    gc.name = g.contains("name") && g["name"].is_string() ? g["name"].get<std::string>()
                                                          : "g" + std::to_string(i + 1);
    gc.bias_dph = number(g, "bias_dph", p);
    gc.sf_ppm = number(g, "sf_ppm", p);
    gc.asym_ppm = number_or(g, "asym_ppm", p, 0.0);
    if (g.contains("thermal") && !g["thermal"].is_null()) {
      const json& t = g["thermal"];
      const std::string tp = p + "thermal.";
      if (!t.is_object())
        throw std::invalid_argument("calibration: " + tp.substr(0, tp.size() - 1) + " is not an object");
      core::ThermalModel m;
      m.preset = "custom";
      m.reference_temp_c = number(t, "reference_temp_c", tp);
      if (!t.contains("coefficients") || !t["coefficients"].is_object())
        throw std::invalid_argument("calibration: " + tp + "coefficients must be an object");
      for (auto it = t["coefficients"].begin(); it != t["coefficients"].end(); ++it) {
        const std::string& k = it.key();
        if (k.size() != 3 || k[0] != 'c' || !std::isdigit(static_cast<unsigned char>(k[1])) ||
            !std::isdigit(static_cast<unsigned char>(k[2])))
          throw std::invalid_argument("calibration: " + tp + "coefficients." + k + " is not a c<p><q> key");
        if (!it->is_number())
          throw std::invalid_argument("calibration: " + tp + "coefficients." + k + " is not a number");
        m.terms.push_back({k[1] - '0', k[2] - '0', it->get<double>()});
      }
      gc.thermal = m;
    }
    c.gyros.push_back(gc);
  }
  const auto n = static_cast<Eigen::Index>(c.gyros.size());
  if (!j.contains("axes") || !j["axes"].is_array() || static_cast<Eigen::Index>(j["axes"].size()) != n)
    throw std::invalid_argument("calibration: axes must have one row per gyro");
  c.axes.resize(n, 3);
  for (Eigen::Index r = 0; r < n; ++r) {
    const json& row = j["axes"][static_cast<std::size_t>(r)];
    if (!row.is_array() || row.size() != 3)
      throw std::invalid_argument("calibration: axes[" + std::to_string(r) + "] must be [x, y, z]");
    for (int k = 0; k < 3; ++k) {
      if (!row[static_cast<std::size_t>(k)].is_number())
        throw std::invalid_argument("calibration: axes[" + std::to_string(r) + "] has a non-number");
      c.axes(r, k) = row[static_cast<std::size_t>(k)].get<double>();
    }
    const double norm = c.axes.row(r).norm();
    if (std::abs(norm - 1.0) > 1e-3)
      throw std::invalid_argument("calibration: axes[" + std::to_string(r) + "] is not a unit vector");
  }
  if (j.contains("misalignment_arcsec") && j["misalignment_arcsec"].is_object()) {
    const json& m = j["misalignment_arcsec"];
    auto a = [&](const char* k) {
      return units::arcsec_to_rad(number_or(m, k, "misalignment_arcsec.", 0.0));
    };
    c.misalignment =
        core::Misalignment{a("d12"), a("d13"), a("d21"), a("d23"), a("d31"), a("d32"), a("d42"), a("d43")};
  }
  if (j.contains("validity")) {
    const json& v = j["validity"];
    if (!v.is_object()) throw std::invalid_argument("calibration: validity is not an object");
    std::tie(c.validity.temp_min_c, c.validity.temp_max_c) = range(v, "temp_c", "validity.", -40.0, 85.0);
    std::tie(c.validity.grad_min_c_per_min, c.validity.grad_max_c_per_min) =
        range(v, "grad_c_per_min", "validity.", -1.0, 1.0);
    c.validity.max_rate_dps = number_or(v, "rate_dps", "validity.", 10.0);
  }
  return c;
}

Calibration Calibration::load(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument("calibration file '" + path + "' cannot be opened");
  json j;
  try {
    in >> j;
  } catch (const json::parse_error& e) {
    throw std::invalid_argument("calibration file '" + path + "' is not valid JSON: " + e.what());
  }
  try {
    return from_json(j);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(path + ": " + e.what());
  }
}

void Calibration::save(const std::string& path) const {
  std::ofstream out(path, std::ios::trunc);
  out << to_json().dump(2) << "\n";
  if (!out) throw std::runtime_error("cannot write the calibration file '" + path + "'");
}

Compensator::Compensator(Calibration c, double rate_hz, double window_s)
    : cal_(std::move(c)), rate_hz_(rate_hz) {
  if (cal_.gyros.empty()) throw std::invalid_argument("compensator: the calibration has no gyros");
  if (!(rate_hz_ > 0.0)) throw std::invalid_argument("compensator: rate_hz must be > 0");
  if (!(window_s >= 2.0)) throw std::invalid_argument("compensator: gradient window must be ≥ 2 s");
  const auto n = static_cast<Eigen::Index>(cal_.gyros.size());
  if (cal_.axes.rows() != n || cal_.axes.cols() != 3)
    throw std::invalid_argument("compensator: axes must be " + std::to_string(n) + " × 3");
  Eigen::FullPivLU<Eigen::MatrixXd> lu(cal_.axes.transpose() * cal_.axes);
  if (lu.rank() < 3) throw std::invalid_argument("compensator: the axes do not span three dimensions");
  pinv_ = lu.inverse() * cal_.axes.transpose();
  nominal_ = nominal_axes(cal_.gyros.size());
  window_means_ = static_cast<std::size_t>(std::lround(window_s));
  temps_.resize(cal_.gyros.size());
}

double Compensator::gradient_c_per_min(std::size_t j) const { return temps_.at(j).gradient; }

CompensatedSample Compensator::apply(const std::vector<double>& rate, const std::vector<double>& temp,
                                     std::int64_t index) {
  const std::size_t n = cal_.gyros.size();
  if (rate.size() < n)
    throw std::invalid_argument("compensator: sample has " + std::to_string(rate.size()) +
                                " rates, the calibration " + std::to_string(n));
  CompensatedSample out;
  out.index = index;
  const int per_mean = std::max(1, static_cast<int>(std::lround(rate_hz_)));
  Eigen::VectorXd m(static_cast<Eigen::Index>(n));
  bool valid = true;
  for (std::size_t j = 0; j < n; ++j) {
    const GyroCalibration& g = cal_.gyros[j];
    double drift_dph = g.bias_dph;
    if (j < temp.size()) {
      TempTrack& tt = temps_[j];
      tt.sum += temp[j];
      if (++tt.count == per_mean) {  // a new 1 s mean: update the gradient (LSQ slope)
        tt.means.push_back(tt.sum / tt.count);
        tt.sum = 0.0;
        tt.count = 0;
        if (tt.means.size() > window_means_) tt.means.pop_front();
        const std::size_t k = tt.means.size();
        if (k >= 2) {
          double sx = 0, sy = 0, sxx = 0, sxy = 0;
          for (std::size_t i = 0; i < k; ++i) {
            const double x = static_cast<double>(i), y = tt.means[i];
            sx += x, sy += y, sxx += x * x, sxy += x * y;
          }
          const double kk = static_cast<double>(k);
          tt.gradient = (kk * sxy - sx * sy) / (kk * sxx - sx * sx) * 60.0;  // per 1 s mean → per minute
        }
      }
      if (temp[j] < cal_.validity.temp_min_c || temp[j] > cal_.validity.temp_max_c ||
          tt.gradient < cal_.validity.grad_min_c_per_min || tt.gradient > cal_.validity.grad_max_c_per_min)
        valid = false;
      if (g.thermal) drift_dph += g.thermal->drift_dph(temp[j], tt.gradient);
    }
    const double e = rate[j] - units::dph_to_rads(drift_dph);
    const double sgn = (e > 0.0) - (e < 0.0);
    m(static_cast<Eigen::Index>(j)) = e / (1.0 + units::ppm(g.sf_ppm) + units::ppm(g.asym_ppm) * sgn);
  }
  out.omega_P = pinv_ * m;
  const Eigen::VectorXd nom = nominal_ * out.omega_P;
  out.rate_rads.assign(nom.data(), nom.data() + nom.size());
  if (units::rads_to_dps(out.omega_P.cwiseAbs().maxCoeff()) > cal_.validity.max_rate_dps) valid = false;
  out.valid = valid;
  ++samples_;
  if (!valid) ++out_of_validity_;
  return out;
}

CompensatedSample Compensator::apply(const core::RawSample& raw) {
  const std::size_t n = std::min<std::size_t>(cal_.gyros.size(), core::kMaxRateChannels);
  std::vector<double> rate(n), temp(std::min<std::size_t>(n, core::kMaxTempChannels));
  for (std::size_t j = 0; j < n; ++j) rate[j] = rate_counts_to_rads(raw.rate[j]);
  for (std::size_t j = 0; j < temp.size(); ++j) temp[j] = temp_counts_to_c(raw.temp[j]);
  return apply(rate, temp, raw.index);
}

}  // namespace fogrig::daq
