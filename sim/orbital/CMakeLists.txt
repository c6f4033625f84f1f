# The in-orbit calibration scenario of `fogrig orbit-sim`: the spacecraft, its FOG unit and star
# tracker simulated, then the pure calibration (procedures/pipelines/orbital_*) run on the
# telemetry and compared with the truth. Not part of the virtual rig (fogrig::sim) and not of the
# pure math library: it links the pipelines it exercises.
fogrig_add_library(orbital_sim DEPS fogrig::core fogrig::pipelines Eigen3::Eigen nlohmann_json::nlohmann_json
  TEST_DEPS fogrig::pipelines_testing)
