# Acceptance testing: specification sheets, units, decision rules, verdicts (pure: no I/O but
# reading a sheet's file). Depends on the pipelines' result contract only.
fogrig_add_library(acceptance
  DEPS fogrig::pipelines nlohmann_json::nlohmann_json OpenSSL::Crypto)
