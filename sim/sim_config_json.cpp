// to_json() of sim_config.hpp: the resolved config, every key (docs/sim-config.md).
#include "core/gyro_model_json.hpp"
#include "sim/sim_config.hpp"

namespace fogrig::sim {

using nlohmann::json;

namespace {

json imu_json(const ImuConfig& imu) {
  json gyros = json::array();
  for (const GyroConfig& g : imu.gyros) {
    json gyro = core::to_json(g.error);  // the model's keys (core/gyro_model_json.hpp)
    gyro["temp_offset_c"] = g.temp_offset_c;
    gyros.push_back(std::move(gyro));
  }
  json accels = json::array();
  for (const auto& a : imu.accels)
    accels.push_back({{"bias_ug", a.bias_ug}, {"noise_ug_rthz", a.noise_ug_rthz}});
  const MisalignmentConfig& d = imu.misalignment_arcsec;
  return json{
      {"unit", core::name_of(imu.unit, kImuUnitNames)},
      {"type", core::name_of(imu.unit, kImuTypeNames)},
      {"rate_hz", imu.rate_hz},
      {"baud", imu.baud},
      {"range_dps", imu.range_dps},
      {"noise", imu.noise},
      {"errors", imu.errors},
      {"start_streaming", imu.start_streaming},
      {"serial", imu.serial},
      {"part_number", imu.part_number},
      {"hardware_revision", imu.hardware_revision},
      {"bias_turn_on_sigma_dph", imu.bias_turn_on_sigma_dph},
      {"gyros", gyros},
      {"accels", accels},
      {"bit_fail_sensors", imu.bit_fail_sensors},
      {"bit_unit_failure", imu.bit_unit_failure},
      {"line_noise", {{"ber", imu.line_noise.ber}, {"drop_byte_rate", imu.line_noise.drop_byte_rate}}},
      {"misalignment_arcsec",
       {{"d12", d.d12},
        {"d13", d.d13},
        {"d21", d.d21},
        {"d23", d.d23},
        {"d31", d.d31},
        {"d32", d.d32},
        {"d42", d.d42},
        {"d43", d.d43}}}};
}

}  // namespace

json to_json(const SimConfig& c) {
  json units = json::array();
  for (const UnitConfig& u : c.units) {
    json entry = imu_json(u.imu);
    entry["seed"] = u.seed;
    units.push_back(std::move(entry));
  }
  const TurntableConfig& t = c.turntable;
  return json{
      {"seed", c.seed},
      {"site", {{"lat_deg", c.site.lat_deg}, {"lon_deg", c.site.lon_deg}, {"height_m", c.site.height_m}}},
      {"magnetic",
       {{"model", c.magnetic.model},
        {"pole_lat_deg", c.magnetic.pole_lat_deg},
        {"pole_lon_deg", c.magnetic.pole_lon_deg},
        {"b0_nt", c.magnetic.b0_nt},
        {"shield_attenuation", c.magnetic.shield_attenuation}}},
      {"imu", imu_json(c.imu)},
      {"turntable",
       {{"axes", t.axes},
        {"zero_azimuth_deg", t.zero_azimuth_deg},
        {"survey_error_arcsec", t.survey_error_arcsec},
        {"position_noise_arcsec", t.position_noise_arcsec},
        {"resolution_arcsec", t.resolution_arcsec},
        {"rate_stability_ppm", t.rate_stability_ppm},
        {"wobble_arcsec", t.wobble_arcsec},
        {"axis_nonorthogonality_arcsec", t.axis_nonorthogonality_arcsec},
        {"level_error_arcsec", t.level_error_arcsec},
        {"max_rate_dps", t.max_rate_dps},
        {"max_acc_dps2", t.max_acc_dps2},
        {"port", t.port}}},
      {"chamber",
       {{"air_time_constant_s", c.chamber.air_time_constant_s},
        {"imu_time_constant_s", c.chamber.imu_time_constant_s},
        {"ambient_c", c.chamber.ambient_c},
        {"min_c", c.chamber.min_c},
        {"max_c", c.chamber.max_c},
        {"port", c.chamber.port}}},
      {"coil",
       {{"ut_per_a", c.coil.ut_per_a},
        {"max_current_a", c.coil.max_current_a},
        {"azimuth_deg", c.coil.azimuth_deg},
        {"elevation_deg", c.coil.elevation_deg},
        {"time_constant_s", c.coil.time_constant_s},
        {"resolution_a", c.coil.resolution_a},
        {"port", c.coil.port}}},
      {"control", {{"port", c.control.port}}},
      {"units", units},
  };
}

}  // namespace fogrig::sim
