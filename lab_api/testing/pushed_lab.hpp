// Test support of the lab API (header-only, linked only by lab_api's tests and benches): a
// throwaway PostgreSQL cluster for a test suite with the rig databases the suite builds pushed
// into it under their rig ids, and the requests the tests send to a handler.
//
//   static void SetUpTestSuite() {
//     lab_ = PushedLab::make({"rig-a", "rig-b"}, [](const PushedLab::Dbs& dbs) { … build them … });
//   }
//   void SetUp() override {
//     if (!lab_testing::postgres_bin_dir()) GTEST_SKIP() << kNoPostgres;
//     ASSERT_TRUE(lab_) << "the suite's set-up failed (above)";  // a set-up that threw fails, never skips
//   }
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "lab/push.hpp"
#include "lab/testing/pg_server.hpp"
#include "lab_api/serve_api.hpp"
#include "storage/testing/support.hpp"
#include "web/router.hpp"

namespace fogrig::lab_api::test_support {

inline constexpr const char* kNoPostgres =
    "no PostgreSQL binaries under /usr/lib/postgresql (scripts/install-deps)";

class PushedLab {
 public:
  using Dbs = std::map<std::string, std::string>;  // rig id → its SQLite file

  // The cluster, one empty database file per rig (build fills them), all pushed; nullptr on a
  // machine without the PostgreSQL binaries (the suite skips).
  static std::unique_ptr<PushedLab> make(const std::vector<std::string>& rigs,
                                         const std::function<void(const Dbs&)>& build) {
    if (!lab_testing::postgres_bin_dir()) return nullptr;
    std::unique_ptr<PushedLab> lab(new PushedLab());
    for (const auto& rig : rigs) lab->dbs_[rig] = lab->tmp_.file(rig + ".db");
    build(lab->dbs_);
    for (const auto& [rig, db] : lab->dbs_) {
      lab::PushOptions o;
      o.rig_id = rig;
      lab::LabPusher(db, lab->server_.conninfo(), o).push_all();
    }
    return lab;
  }

  const Dbs& dbs() const { return dbs_; }
  const std::string& db(const std::string& rig) const { return dbs_.at(rig); }
  std::string conninfo() const { return server_.conninfo(); }
  lab_testing::PgServer& server() { return server_; }
  std::string file(const std::string& name) const { return tmp_.file(name); }  // in the suite's temp dir
  LabServeOptions options(int connections = 2) const {
    LabServeOptions o;
    o.conninfo = server_.conninfo();
    o.connections = connections;
    return o;
  }

 private:
  PushedLab() = default;
  lab_testing::PgServer server_;
  storage::testing::TempDir tmp_;
  Dbs dbs_;
};

// A GET from loopback, with a bearer token when one is given.
inline web::Response get(const web::Handler& h, const std::string& target, const std::string& token = {}) {
  auto req = web::Request::from_target("GET", target);
  req.remote_address = "127.0.0.1";
  if (!token.empty()) req.headers["Authorization"] = "Bearer " + token;
  return h(req);
}

inline nlohmann::json body(const web::Response& r) { return nlohmann::json::parse(r.body); }

// A lab answer without its "rig" member: what the rig itself answers.
inline nlohmann::json without_rig(nlohmann::json j) {
  j.erase("rig");
  return j;
}

// A ground-calibration result whose diagnostics carry a calibration file (web::calibration_file_of).
inline nlohmann::json calibration_result(const std::string& serial, double bias_dph) {
  return {{"pipeline", "ground-calibration"},
          {"verdict", "calibrated"},
          {"parameters", {{{"name", "bias_g1"}, {"estimate", bias_dph}, {"unit", "deg/h"}}}},
          {"diagnostics",
           {{"calibration",
             {{"format", "fogrig-calibration"},
              {"unit_serial", serial},
              {"bias_dph", {bias_dph, 0.0, 0.0, 0.0}}}}}}};
}

}  // namespace fogrig::lab_api::test_support
