// LineQueue over a real pty: items in, the same bytes out to the reader and the record file,
// whole items counted, the line noise reproducible from its seed and accounted for.
#include "sim/line_queue.hpp"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <bit>
#include <cstdio>
#include <numeric>
#include <vector>

namespace fogrig::sim {
namespace {

using Bytes = std::vector<std::uint8_t>;

Bytes counting_bytes(std::size_t n, std::uint8_t first) {
  Bytes b(n);
  std::iota(b.begin(), b.end(), first);
  return b;
}

// The pty's slave opened like a host's serial port (non-blocking).
class LineReader {
 public:
  explicit LineReader(const Pty& pty)
      : fd_(::open(pty.slave_path().c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK)) {}
  ~LineReader() {
    if (fd_ >= 0) ::close(fd_);
  }
  LineReader(const LineReader&) = delete;
  LineReader& operator=(const LineReader&) = delete;
  bool open() const { return fd_ >= 0; }
  Bytes read_all() const {
    Bytes out;
    std::uint8_t buf[512];
    for (ssize_t n; (n = ::read(fd_, buf, sizeof buf)) > 0;) out.insert(out.end(), buf, buf + n);
    return out;
  }

 private:
  int fd_;
};

TEST(LineQueue, CleanLineWritesItemsAsQueuedAndCountsWholeFrames) {
  Pty pty;
  LineQueue line(1);
  const Bytes frame_a = counting_bytes(44, 0), reply = counting_bytes(28, 100),
              frame_b = counting_bytes(44, 200);
  EXPECT_FALSE(line.push(frame_a, true).any());
  EXPECT_FALSE(line.push(reply, false).any());
  EXPECT_FALSE(line.push(frame_b, true).any());
  EXPECT_EQ(line.queued_bytes(), 116u);

  LineReader reader(pty);
  ASSERT_TRUE(reader.open());
  std::FILE* record = std::tmpfile();
  ASSERT_NE(record, nullptr);
  const LineWritten out = line.write_to(pty, record);
  EXPECT_EQ(out.bytes, 116u);
  EXPECT_EQ(out.frames, 2u);  // the reply is not a frame
  EXPECT_TRUE(line.empty());

  Bytes expected = frame_a;
  expected.insert(expected.end(), reply.begin(), reply.end());
  expected.insert(expected.end(), frame_b.begin(), frame_b.end());
  EXPECT_EQ(reader.read_all(), expected);
  std::rewind(record);
  Bytes recorded(200);
  recorded.resize(std::fread(recorded.data(), 1, recorded.size(), record));
  std::fclose(record);
  EXPECT_EQ(recorded, expected);
}

TEST(LineQueue, DiscardDropsWhatIsQueued) {
  LineQueue line(1);
  line.push(counting_bytes(44, 0), true);
  line.push(counting_bytes(28, 0), false);
  EXPECT_EQ(line.discard(), 72u);
  EXPECT_TRUE(line.empty());
  EXPECT_EQ(line.discard(), 0u);
}

// Pushes 200 frames of zeros through the noise; returns what reached the queue, written out.
Bytes noisy_line(std::uint64_t seed, LineNoiseConfig noise, LineHits& total) {
  Pty pty;
  LineReader reader(pty);
  LineQueue line(seed);
  line.set_noise(noise);
  total = {};
  Bytes out;
  for (int i = 0; i < 200; ++i) {
    const LineHits h = line.push(Bytes(44, 0), true);
    total.bits_flipped += h.bits_flipped;
    total.bytes_dropped += h.bytes_dropped;
    line.write_to(pty, nullptr);
    const Bytes got = reader.read_all();
    out.insert(out.end(), got.begin(), got.end());
  }
  return out;
}

TEST(LineQueue, FlipsAreTheSetBitsOfZerosAndReproducibleFromTheSeed) {
  LineHits hits;
  const Bytes out = noisy_line(7, {.ber = 1e-3, .drop_byte_rate = 0.0}, hits);
  ASSERT_EQ(out.size(), 200u * 44u);
  std::uint64_t ones = 0;
  for (std::uint8_t b : out) ones += static_cast<std::uint64_t>(std::popcount(b));
  EXPECT_EQ(ones, hits.bits_flipped);
  EXPECT_GT(hits.bits_flipped, 20u);  // ≈ 70 expected (200·44·8·1e-3)
  EXPECT_LT(hits.bits_flipped, 150u);
  EXPECT_EQ(hits.bytes_dropped, 0u);

  LineHits again;
  EXPECT_EQ(noisy_line(7, {.ber = 1e-3, .drop_byte_rate = 0.0}, again), out);
  EXPECT_EQ(again.bits_flipped, hits.bits_flipped);
  LineHits other;
  EXPECT_NE(noisy_line(8, {.ber = 1e-3, .drop_byte_rate = 0.0}, other), out);
}

TEST(LineQueue, DroppedBytesNeverReachTheLine) {
  LineHits hits;
  const Bytes out = noisy_line(3, {.ber = 0.0, .drop_byte_rate = 0.01}, hits);
  EXPECT_EQ(hits.bits_flipped, 0u);
  EXPECT_GT(hits.bytes_dropped, 30u);  // ≈ 88 expected (200·44·0.01)
  EXPECT_LT(hits.bytes_dropped, 160u);
  EXPECT_EQ(out.size() + hits.bytes_dropped, 200u * 44u);
}

}  // namespace
}  // namespace fogrig::sim
