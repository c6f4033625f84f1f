// fogrig acquire --device PATH [--baud N] --samples N --out FILE.csv [--timeout-s S]
//                [--unit auto|space|launch-vehicle]
//
// Reads N samples from a FOG unit on a serial device into a CSV (daq/sample_csv.hpp; the
// columns of the unit type, detected by its sync unless --unit fixes it) and prints
// the link statistics as the last stdout line (daq/capture_replay.hpp summary_json). The
// counts cover every byte read until the link stopped, so `frames` may exceed N by the frames
// that arrived in the same read as the Nth. Exit 0 when N samples were written, 1 on timeout.
#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/io_context.hpp>
#include <fstream>
#include <iostream>
#include <optional>
#include <thread>

#include "app/commands/registry.hpp"
#include "daq/acquisition.hpp"
#include "daq/capture_replay.hpp"
#include "daq/sample_csv.hpp"
#include "daq/serial_link.hpp"
#include "daq/unit_driver.hpp"

namespace fogrig::app {
namespace {

struct AcquireOptions {
  std::string device;
  unsigned baud = 921600;
  std::uint64_t samples = 0;
  std::string out;
  double timeout_s = 0.0;  // 0: 10 s + twice the nominal duration at 200 Hz
  std::string unit = "auto";
};

int acquire(const AcquireOptions& o) {
  std::optional<daq::UnitType> unit;
  if (o.unit != "auto") {
    unit = daq::unit_type_from_name(o.unit);
    if (!unit) throw CommandError("--unit: \"" + o.unit + "\" is not one of auto, space, launch-vehicle");
  }
  std::ofstream csv(o.out, std::ios::binary | std::ios::trunc);
  if (!csv) throw CommandError("cannot create --out " + o.out);
  daq::CsvSampleSink sink(csv, unit);
  daq::Acquisition acq(sink, {.rate_hz = 0.0, .max_samples = o.samples});

  boost::asio::io_context io;
  auto link = daq::SerialLink::create(
      io, {.device = o.device, .baud = o.baud, .decoder = {.unit = unit}},
      [&acq](const daq::FogFrame& f) { acq.on_frame(f); },
      [&acq](const daq::LinkEvent& e) {
        std::cerr << "fogrig acquire: link " << daq::to_string(e.kind) << ": " << e.message << "\n";
        acq.on_link_event(e);
        if (e.kind == daq::LinkEventKind::gave_up) acq.stop();
      });
  try {
    link->start();
  } catch (const daq::LinkError& e) {
    throw CommandError(std::string(e.what()) + " (give the unit's device with --device PATH)");
  }
  auto guard = boost::asio::make_work_guard(io);
  std::thread io_thread([&io] { io.run(); });

  const double timeout_s =
      o.timeout_s > 0 ? o.timeout_s : 10.0 + 2.0 * static_cast<double>(o.samples) / 200.0;
  bool done = false;
  std::exception_ptr error;
  try {
    done = acq.wait_for_samples(o.samples,
                                std::chrono::milliseconds(static_cast<std::int64_t>(timeout_s * 1000)));
  } catch (...) {
    error = std::current_exception();
  }
  acq.stop();
  link->stop();
  guard.reset();
  io_thread.join();
  sink.finish();
  if (error) std::rethrow_exception(error);
  const auto got = acq.status().samples;
  std::cout << daq::summary_json(link->stats().decoder) << std::endl;
  if (!done) {
    std::cerr << "fogrig acquire: timed out after " << timeout_s << " s with " << got << " of " << o.samples
              << " samples (is the unit streaming? try --timeout-s)\n";
    return 1;
  }
  return 0;
}

FOGRIG_COMMAND(
    "acquire", "Acquire N samples from a FOG unit on a serial device into a CSV",
    [](CLI::App& sub) -> CommandAction {
      auto o = std::make_shared<AcquireOptions>();
      sub.add_option("--device", o->device, "serial device of the unit (e.g. /dev/ttyUSB0)")->required();
      sub.add_option("--baud", o->baud, "baud rate")->capture_default_str();
      sub.add_option("--samples", o->samples, "number of samples to write")
          ->required()
          ->check(CLI::Range(std::uint64_t{1}, std::uint64_t{1} << 40));
      sub.add_option("--out", o->out, "CSV file to write")->required();
      sub.add_option("--unit", o->unit, "unit type: auto (by sync), space, launch-vehicle")
          ->capture_default_str();
      sub.add_option("--timeout-s", o->timeout_s, "give up after this many seconds (default 10 + 2 N / 200)")
          ->check(CLI::NonNegativeNumber);
      return [o] { return acquire(*o); };
    });

}  // namespace
}  // namespace fogrig::app
