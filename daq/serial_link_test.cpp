// SerialLink over real pseudo-terminals: exact frames and counts, reconnect through a re-pointed
// symlink (how a udev-stable device path behaves), giving up, and command lines to the unit.
#include "daq/serial_link.hpp"

#include <gtest/gtest.h>

#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/io_context.hpp>
#include <filesystem>
#include <mutex>
#include <thread>
#include <vector>

#include "daq/acquisition.hpp"
#include "daq/testing/pty.hpp"
#include "daq/testing/synthetic_stream.hpp"

namespace fogrig::daq {
namespace {

using namespace std::chrono_literals;
using testing::eventually;
using testing::make_healthy_frame;
using testing::make_synthetic_stream;
using testing::PtyPair;
using testing::SyntheticStreamOptions;

// Runs an io_context on two threads for the test's lifetime.
class IoThreads {
 public:
  IoThreads() : guard_(io.get_executor()) {
    for (int i = 0; i < 2; ++i) threads_.emplace_back([this] { io.run(); });
  }
  ~IoThreads() {
    guard_.reset();
    io.stop();
    for (auto& t : threads_) t.join();
  }
  boost::asio::io_context io;

 private:
  boost::asio::executor_work_guard<boost::asio::io_context::executor_type> guard_;
  std::vector<std::thread> threads_;
};

struct Recorder {
  std::mutex mu;
  std::vector<FogFrame> frames;
  std::vector<LinkEvent> events;
  void frame(const FogFrame& f) {
    std::lock_guard lock(mu);
    frames.push_back(f);
  }
  void event(const LinkEvent& e) {
    std::lock_guard lock(mu);
    events.push_back(e);
  }
  std::size_t frame_count() {
    std::lock_guard lock(mu);
    return frames.size();
  }
  int count(LinkEventKind k) {
    std::lock_guard lock(mu);
    int n = 0;
    for (const auto& e : events) n += e.kind == k;
    return n;
  }
};

std::shared_ptr<SerialLink> make_link(IoThreads& io, Recorder& rec, SerialLinkOptions o) {
  return SerialLink::create(
      io.io, std::move(o), [&rec](const FogFrame& f) { rec.frame(f); },
      [&rec](const LinkEvent& e) { rec.event(e); });
}

// Writes `bytes` to the master in irregular chunks with short pauses, like a UART would.
void dribble(PtyPair& pty, std::span<const std::uint8_t> bytes) {
  std::size_t p = 0, chunk = 5;
  while (p < bytes.size()) {
    const std::size_t n = std::min(chunk, bytes.size() - p);
    ASSERT_TRUE(pty.write_all(bytes.subspan(p, n)));
    p += n;
    chunk = chunk * 13 % 301 + 1;
    if (p % 7 == 0) std::this_thread::sleep_for(200us);
  }
}

TEST(SerialLink, ExactFramesAndCountsOverPty) {
  SyntheticStreamOptions o;
  o.seed = 11;
  o.frames = 1500;
  o.garbage_prob = 0.02;
  o.drop_prob = 0.02;
  o.corrupt_payload_prob = 0.02;
  o.corrupt_sync_prob = 0.01;
  o.truncate_prob = 0.01;
  o.fake_sync_prob = 0.1;
  o.fault_prob = 0.01;
  const auto s = make_synthetic_stream(o);

  PtyPair pty;
  IoThreads io;
  Recorder rec;
  auto link = make_link(io, rec, {.device = pty.slave_path(), .baud = 921600});
  link->start();
  std::thread writer([&] { dribble(pty, s.bytes); });
  writer.join();
  ASSERT_TRUE(eventually([&] { return link->stats().decoder.bytes == s.bytes.size(); }))
      << link->stats().decoder.bytes << " of " << s.bytes.size();
  link->stop();
  {
    std::lock_guard lock(rec.mu);
    EXPECT_EQ(rec.frames, s.frames);
  }
  const auto st = link->stats();
  EXPECT_EQ(st.decoder, s.expected);
  EXPECT_EQ(st.losses, 0u);
  EXPECT_EQ(rec.count(LinkEventKind::opened), 1);
  EXPECT_EQ(rec.count(LinkEventKind::no_sync), 0) << "short garbage bursts are not a wrong baud rate";
  EXPECT_TRUE(st.in_sync);
}

TEST(SerialLink, StartOnMissingDeviceNamesIt) {
  IoThreads io;
  Recorder rec;
  auto link = make_link(io, rec, {.device = "/dev/does-not-exist-fogrig"});
  try {
    link->start();
    FAIL() << "expected LinkError";
  } catch (const LinkError& e) {
    EXPECT_NE(std::string(e.what()).find("/dev/does-not-exist-fogrig"), std::string::npos) << e.what();
  }
}

std::vector<std::uint8_t> link_frames_bytes(std::uint16_t first, int n) {
  std::vector<std::uint8_t> b;
  for (int i = 0; i < n; ++i) {
    const auto c = static_cast<std::uint16_t>(first + i);
    const auto w = encode_fog_frame(make_healthy_frame(c, 5000u * c, i));
    b.insert(b.end(), w.begin(), w.end());
  }
  return b;
}

class CountingSink : public SampleSink {
 public:
  void on_sample(const core::RawSample& s) override {
    std::lock_guard lock(mu);
    samples.push_back(s);
  }
  std::mutex mu;
  std::vector<core::RawSample> samples;
};

TEST(SerialLink, ReconnectsWhenSymlinkedDeviceReturns) {
  const auto dir = std::filesystem::temp_directory_path() / ("fogrig_link_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const auto link_path = dir / "imu0";
  auto pty_a = std::make_unique<PtyPair>();
  std::filesystem::create_symlink(pty_a->slave_path(), link_path);

  IoThreads io;
  Recorder rec;
  CountingSink sink;
  Acquisition acq(sink);
  auto link = SerialLink::create(
      io.io, {.device = link_path.string(), .reconnect_interval = 20ms, .reconnect_timeout = 5000ms},
      [&](const FogFrame& f) {
        rec.frame(f);
        acq.on_frame(f);
      },
      [&](const LinkEvent& e) {
        rec.event(e);
        acq.on_link_event(e);
      });
  link->start();
  ASSERT_TRUE(pty_a->write_all(link_frames_bytes(0, 100)));
  const auto part = encode_fog_frame(make_healthy_frame(100, 500000));
  ASSERT_TRUE(pty_a->write_all(std::span(part).first(20)));  // the cable is pulled mid-frame
  ASSERT_TRUE(acq.wait_for_samples(100, 5s));
  ASSERT_TRUE(eventually([&] { return link->stats().decoder.bytes == 100 * 44 + 20; }));

  pty_a->close_master();
  std::filesystem::remove(link_path);  // the device node goes with the device (its pts number is recycled)
  ASSERT_TRUE(eventually([&] { return rec.count(LinkEventKind::lost) == 1; }));
  EXPECT_FALSE(link->stats().connected);
  std::this_thread::sleep_for(100ms);  // a few failed reopen attempts

  // The device comes back under the same stable path (a new pty behind the symlink).
  auto pty_b = std::make_unique<PtyPair>();
  const auto tmp = dir / "imu0.new";
  std::filesystem::create_symlink(pty_b->slave_path(), tmp);
  std::filesystem::rename(tmp, link_path);
  ASSERT_TRUE(eventually([&] { return rec.count(LinkEventKind::reconnected) == 1; }));
  ASSERT_TRUE(pty_b->write_all(link_frames_bytes(150, 100)));  // the unit kept running: 50 samples missed
  ASSERT_TRUE(acq.wait_for_samples(200, 5s));
  ASSERT_TRUE(eventually([&] { return link->stats().decoder.frames == 200; }));  // stats follow the callbacks
  link->stop();

  const auto st = link->stats();
  EXPECT_EQ(st.losses, 1u);
  EXPECT_EQ(st.reconnects, 1u);
  EXPECT_EQ(st.decoder.frames, 200u);
  EXPECT_EQ(st.decoder.lost_samples, 0u);    // baseline reset: no loss counted across the break
  EXPECT_EQ(st.decoder.garbage_bytes, 20u);  // the partial frame
  EXPECT_EQ(st.decoder.sync_losses, 0u);
  const auto as = acq.status();
  EXPECT_EQ(as.discontinuities, 1u);
  std::lock_guard lock(sink.mu);
  ASSERT_EQ(sink.samples.size(), 200u);
  EXPECT_EQ(sink.samples[99].index, 99);
  EXPECT_EQ(sink.samples[100].index, 150);  // from the time tag across the reconnect
  EXPECT_EQ(sink.samples[199].index, 249);
  std::filesystem::remove_all(dir);
}

TEST(SerialLink, GivesUpAfterReconnectTimeout) {
  // Through a symlink that goes away with the device: a bare /dev/pts/N number is recycled by
  // the next pty any process opens (tests run in parallel), which would "reconnect" the link.
  auto pty = std::make_unique<PtyPair>();
  const auto dir = std::filesystem::temp_directory_path() / ("fogrig_giveup_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto link_path = dir / "imu";
  std::filesystem::create_symlink(pty->slave_path(), link_path);
  IoThreads io;
  Recorder rec;
  auto link = make_link(
      io, rec, {.device = link_path.string(), .reconnect_interval = 10ms, .reconnect_timeout = 150ms});
  link->start();
  std::filesystem::remove(link_path);
  pty.reset();
  ASSERT_TRUE(eventually([&] { return rec.count(LinkEventKind::gave_up) == 1; }, 3s));
  EXPECT_EQ(rec.count(LinkEventKind::lost), 1);
  EXPECT_EQ(rec.count(LinkEventKind::reconnected), 0);
  EXPECT_NE(link->stats().last_error.find("gave up"), std::string::npos) << link->stats().last_error;
  std::filesystem::remove_all(dir);
}

TEST(SerialLink, SendsCommandLinesToTheUnit) {
  PtyPair pty;
  IoThreads io;
  Recorder rec;
  auto link = make_link(io, rec, {.device = pty.slave_path()});
  link->start();
  link->set_data_rate(200);
  link->set_streaming(true);
  link->request_bit();
  std::string got;
  ASSERT_TRUE(eventually([&] {
    got += pty.read_some(10ms);
    return got.size() >= 23;
  }));
  EXPECT_EQ(got, "=DR,200\r\n=STREAM,1\r\n?BIT\r\n");
  EXPECT_TRUE(eventually([&] { return link->stats().commands_sent == 3; }));
  link->stop();
}

// What a UART receiving at `rx_baud` reads from a line driven at `tx_baud` (8N1, LSB first,
// idle high): the receiver waits for a falling edge, samples the 8 data bits at the middle of
// its own bit times, and passes the byte on whatever the stop bit (a framing error still
// yields a byte, as Linux does without INPCK/PARMRK). An independent model of a wrong baud rate.
std::vector<std::uint8_t> uart_resample(std::span<const std::uint8_t> tx, double tx_baud, double rx_baud) {
  std::vector<bool> line;  // one entry per tx bit time
  line.reserve(tx.size() * 10 + 10);
  for (int i = 0; i < 10; ++i) line.push_back(true);
  for (std::uint8_t b : tx) {
    line.push_back(false);
    for (int k = 0; k < 8; ++k) line.push_back(((b >> k) & 1) != 0);
    line.push_back(true);
  }
  const double rx_bit = tx_baud / rx_baud;  // receiver bit time in tx bit times
  auto level = [&](double t) {
    const auto i = static_cast<std::size_t>(t);
    return i >= line.size() ? true : static_cast<bool>(line[i]);
  };
  std::vector<std::uint8_t> rx;
  double t = 0.0;
  const double step = std::min(1.0, rx_bit) / 4.0;  // edge search resolution
  while (t < static_cast<double>(line.size())) {
    if (level(t)) {
      t += step;
      continue;
    }
    std::uint8_t b = 0;  // t: the falling edge of a start bit
    for (int k = 0; k < 8; ++k)
      if (level(t + (1.5 + k) * rx_bit)) b = static_cast<std::uint8_t>(b | (1u << k));
    rx.push_back(b);
    t += 9.5 * rx_bit;  // the middle of the stop bit: look for the next start from there
  }
  return rx;
}

TEST(SerialLink, WrongBaudRateIsReportedNotDecodedSilently) {
  // The model first: at the right baud the resampler returns the bytes unchanged.
  const auto good = link_frames_bytes(100, 200);
  ASSERT_EQ(uart_resample(good, 921600, 921600), good);
  for (const double unit_baud : {115200.0, 460800.0}) {
    PtyPair pty;
    IoThreads io;
    Recorder rec;
    auto link = make_link(io, rec, {.device = pty.slave_path(), .baud = 921600});
    link->start();
    // The unit talks at unit_baud, the link listens at 921600.
    const auto wrong = uart_resample(link_frames_bytes(0, 400), unit_baud, 921600);
    ASSERT_GT(wrong.size(), 2048u);
    dribble(pty, wrong);
    ASSERT_TRUE(eventually([&] { return rec.count(LinkEventKind::no_sync) == 1; })) << unit_baud;
    EXPECT_EQ(rec.frame_count(), 0u) << unit_baud;
    {
      const auto st = link->stats();
      EXPECT_FALSE(st.in_sync);
      EXPECT_EQ(st.no_sync_episodes, 1u);
      EXPECT_GE(st.bytes_since_frame, 2048u);
      std::lock_guard lock(rec.mu);
      for (const auto& e : rec.events)
        if (e.kind == LinkEventKind::no_sync) {
          EXPECT_TRUE(e.is_error());
          EXPECT_NE(e.message.find("921600 baud"), std::string::npos) << e.message;
          EXPECT_NE(e.message.find("wrong baud rate"), std::string::npos) << e.message;
          EXPECT_NE(e.message.find(pty.slave_path()), std::string::npos) << e.message;
        }
    }
    // More garbage does not repeat the report; the unit set to the right baud recovers it.
    dribble(pty, wrong);
    dribble(pty, link_frames_bytes(500, 50));
    ASSERT_TRUE(eventually([&] { return rec.count(LinkEventKind::sync_recovered) == 1; })) << unit_baud;
    EXPECT_EQ(rec.count(LinkEventKind::no_sync), 1) << unit_baud;
    ASSERT_TRUE(eventually([&] { return rec.frame_count() == 50u; })) << rec.frame_count();
    EXPECT_TRUE(link->stats().in_sync);
    EXPECT_EQ(link->stats().bytes_since_frame, 0u);
    link->stop();
  }
}

}  // namespace
}  // namespace fogrig::daq
