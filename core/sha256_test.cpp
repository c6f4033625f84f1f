#include "core/sha256.hpp"

#include <gtest/gtest.h>

#include <string>

namespace fogrig::core {
namespace {

// FIPS 180-4 examples (NIST's "SHA256.pdf" test vectors).
TEST(Sha256, MatchesTheNistVectors) {
  EXPECT_EQ(sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(sha256_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(sha256_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
}

TEST(Sha256, StreamedEqualsOneCallAndHexEqualsTheDigest) {
  std::string bytes;
  for (int i = 0; i < 100000; ++i) bytes.push_back(static_cast<char>(i * 7 + 3));
  Sha256 h;
  for (std::size_t at = 0; at < bytes.size(); at += 997) h.update(std::string_view(bytes).substr(at, 997));
  const Sha256Digest streamed = h.digest();
  EXPECT_EQ(streamed, sha256(bytes));
  EXPECT_EQ(to_hex(streamed.data(), streamed.size()), sha256_hex(bytes));
  const unsigned char b[] = {0x00, 0x0f, 0xa5, 0xff};
  EXPECT_EQ(to_hex(b, 4), "000fa5ff");
}

}  // namespace
}  // namespace fogrig::core
