#include "daq/compensation.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <stdexcept>
#include <tuple>

#include "core/gyro_model_json.hpp"
#include "core/json_reader.hpp"
#include "core/units.hpp"
#include "daq/fog_frame.hpp"

namespace fogrig::daq {

using nlohmann::json;

namespace {

using core::ObjectReader;
using core::Range;
using Kind = core::JsonFieldError::Kind;

// The one place the reader's errors become the calibration's, in its words
// ("calibration: gyros[1].sf_ppm is missing", "… is not a number").
std::invalid_argument calibration_error(const core::JsonFieldError& e) {
  switch (e.kind()) {
    case Kind::missing:
      return std::invalid_argument("calibration: " + e.path() + " is missing");
    case Kind::not_object:
      if (e.path().empty()) return std::invalid_argument("calibration: not a JSON object");
      [[fallthrough]];
    case Kind::wrong_type:
      return std::invalid_argument("calibration: " + e.path() + " is not " + e.expected());
    case Kind::invalid:
      return std::invalid_argument("calibration: " + e.path() + " " + e.problem());
    default:
      return std::invalid_argument("calibration: " + std::string(e.what()));
  }
}

double required_number(ObjectReader& r, const std::string& key) {
  double v = 0.0;
  r.required(key);
  r.get(key, v);
  return v;
}

// A [min, max] pair; absent: {lo, hi}.
std::pair<double, double> range(ObjectReader& r, const std::string& key, double lo, double hi) {
  const json* v = r.child(key);
  if (v == nullptr) return {lo, hi};
  if (!v->is_array() || v->size() != 2 || !(*v)[0].is_number() || !(*v)[1].is_number() ||
      (*v)[0].get<double>() > (*v)[1].get<double>())
    r.fail(key, "must be [min, max]");
  return {(*v)[0].get<double>(), (*v)[1].get<double>()};
}

GyroCalibration read_gyro(const json& g, const std::string& path, std::size_t i) {
  ObjectReader r(g, path);
  GyroCalibration gc;
  gc.name = "g" + std::to_string(i + 1);
  r.get("name", gc.name);
  gc.bias_dph = required_number(r, "bias_dph");
  gc.sf_ppm = required_number(r, "sf_ppm");
  r.get("asym_ppm", gc.asym_ppm);
  const json* t = r.child("thermal");
  if (t != nullptr && !t->is_null()) {
    ObjectReader tr(*t, r.path_of("thermal"));
    core::ThermalModel m;
    m.preset = "custom";
    m.reference_temp_c = required_number(tr, "reference_temp_c");
    const json& c = tr.required("coefficients");
    if (!c.is_object()) tr.fail("coefficients", "must be an object");
    m.terms = core::read_thermal_coefficients(c, tr.path_of("coefficients"), Range{}, 18);
    tr.finish();
    gc.thermal = m;
  }
  r.finish();
  return gc;
}

Calibration read_calibration(const json& j) {
  ObjectReader r(j, "");
  std::string format;
  r.get("format", format);
  if (format != "fogrig-calibration") r.fail("format", "must be \"fogrig-calibration\"");
  if (required_number(r, "version") != 1.0) r.fail("version", "must be 1");
  Calibration c;
  r.get("unit_type", c.unit_type);
  if (const json* run = r.child("run"); run != nullptr && !run->is_null()) {
    double v = 0.0;
    r.get("run", v);
    c.run = static_cast<std::int64_t>(v);
  }
  r.get("created_at", c.created_at);
  r.get("rate_hz", c.rate_hz);
  const json* gs = r.child("gyros");
  if (gs == nullptr || !gs->is_array() || gs->empty()) r.fail("gyros", "must be a non-empty array");
  for (std::size_t i = 0; i < gs->size(); ++i)
    c.gyros.push_back(read_gyro((*gs)[i], core::index_path("gyros", i), i));
  const auto n = static_cast<Eigen::Index>(c.gyros.size());
  const json* axes = r.child("axes");
  if (axes == nullptr || !axes->is_array() || static_cast<Eigen::Index>(axes->size()) != n)
    r.fail("axes", "must have one row per gyro");
  c.axes.resize(n, 3);
  for (Eigen::Index row = 0; row < n; ++row) {
    const json& v = (*axes)[static_cast<std::size_t>(row)];
    const std::string p = core::index_path("axes", static_cast<std::size_t>(row));
    if (!v.is_array() || v.size() != 3) core::json_fail(p, "must be [x, y, z]");
    for (int k = 0; k < 3; ++k) {
      if (!v[static_cast<std::size_t>(k)].is_number()) core::json_fail(p, "has a non-number");
      c.axes(row, k) = v[static_cast<std::size_t>(k)].get<double>();
    }
    if (std::abs(c.axes.row(row).norm() - 1.0) > 1e-3) core::json_fail(p, "is not a unit vector");
  }
  if (const json* m = r.child("misalignment_arcsec")) {
    ObjectReader mr(*m, "misalignment_arcsec");
    double d[8] = {};
    const char* names[8] = {"d12", "d13", "d21", "d23", "d31", "d32", "d42", "d43"};
    for (int k = 0; k < 8; ++k) mr.get(names[k], d[k]);
    mr.finish();
    auto a = [](double arcsec) { return units::arcsec_to_rad(arcsec); };
    c.misalignment =
        core::Misalignment{a(d[0]), a(d[1]), a(d[2]), a(d[3]), a(d[4]), a(d[5]), a(d[6]), a(d[7])};
  }
  if (const json* v = r.child("validity")) {
    ObjectReader vr(*v, "validity");
    std::tie(c.validity.temp_min_c, c.validity.temp_max_c) = range(vr, "temp_c", -40.0, 85.0);
    std::tie(c.validity.grad_min_c_per_min, c.validity.grad_max_c_per_min) =
        range(vr, "grad_c_per_min", -1.0, 1.0);
    vr.get("rate_dps", c.validity.max_rate_dps);
    vr.finish();
  }
  r.finish();
  return c;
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
    if (c.thermal)
      th = {{"reference_temp_c", c.thermal->reference_temp_c},
            {"coefficients", core::thermal_coefficients_json(c.thermal->terms)}};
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
  try {
    return read_calibration(j);
  } catch (const core::JsonFieldError& e) {
    throw calibration_error(e);
  }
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
