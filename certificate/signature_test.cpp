#include "certificate/signature.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "certificate/document.hpp"
#include "certificate/testing/support.hpp"
#include "certificate/verify.hpp"

namespace fogrig::certificate {
namespace {

using nlohmann::json;

json signed_certificate(const StationKey& key) {
  return sign_document(build_certificate(testing::context(), testing::acceptance_record()), key);
}

bool verifies(const json& doc) { return verify_signature(doc).valid; }

TEST(Base64, RoundTripsAndRejectsWhatIsNotStrictBase64) {
  for (const std::string& s : std::vector<std::string>{"", "f", "fo", "foo", "foob", "fooba", "foobar",
                                                       std::string("\0\xff\x10", 3)})
    EXPECT_EQ(base64_decode(base64_encode(s), "x"), s);
  EXPECT_EQ(base64_encode("foobar"), "Zm9vYmFy");
  EXPECT_EQ(base64_encode("fo"), "Zm8=");
  for (const char* bad : {"Zm8", "Zm8*", "Z=8=", "Zm9=Zm8=", "Zm9 "})
    EXPECT_THROW(base64_decode(bad, "x"), CertificateError) << bad;
  EXPECT_THROW(base64_decode("Zm9=", "x"), CertificateError);  // stray bits in the last character
}

TEST(StationKey, PemRoundTripAndErrors) {
  const auto key = StationKey::generate();
  const auto again = StationKey::from_private_pem(key.private_pem());
  EXPECT_EQ(again.public_key(), key.public_key());
  EXPECT_EQ(public_key_from_pem(key.public_pem()), key.public_key());
  EXPECT_EQ(public_key_from_pem(key.private_pem()), key.public_key());
  EXPECT_NE(key.private_pem().find("BEGIN PRIVATE KEY"), std::string::npos);
  EXPECT_NE(key.public_pem().find("BEGIN PUBLIC KEY"), std::string::npos);
  try {
    StationKey::from_private_pem("not a key", "station.pem");
    FAIL();
  } catch (const CertificateError& e) {
    EXPECT_NE(std::string(e.what()).find("station.pem: not a PEM private key"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW(StationKey::load("/nonexistent/key.pem"), CertificateError);
  // An RSA key is refused by name.
  const std::string rsa =
      testing::run_command("openssl genpkey -algorithm RSA -pkeyopt rsa_keygen_bits:1024 2>/dev/null");
  ASSERT_NE(rsa.find("PRIVATE KEY"), std::string::npos);
  try {
    StationKey::from_private_pem(rsa, "rsa.pem");
    FAIL();
  } catch (const CertificateError& e) {
    EXPECT_NE(std::string(e.what()).find("not an Ed25519 key"), std::string::npos) << e.what();
  }
}

TEST(Signature, RoundTripSurvivesReformattingAndKeyOrder) {
  const auto key = StationKey::generate();
  const json doc = signed_certificate(key);
  const auto check = verify_signature(doc, key.public_key());
  EXPECT_TRUE(check.valid) << check.message;
  EXPECT_EQ(check.public_key, key.public_key());
  // The file may be indented any way: the canonical bytes are the same.
  for (int indent : {-1, 0, 1, 4}) EXPECT_TRUE(verifies(parse_certificate(doc.dump(indent)))) << indent;
  // The canonical form: sorted keys, no whitespace, no signature member.
  const std::string bytes = canonical_bytes(doc);
  EXPECT_EQ(bytes.find("\"signature\""), std::string::npos);
  EXPECT_EQ(bytes, json::parse(bytes).dump());
  EXPECT_EQ(bytes.rfind("{\"acceptance\":{", 0), 0u);
  EXPECT_EQ(bytes.find('\n'), std::string::npos);
  EXPECT_LT(bytes.find("\"acceptance\""), bytes.find("\"authorised_by\""));
  EXPECT_EQ(canonical_bytes(json::parse(bytes)), bytes);
  // OpenSSL's own verifier agrees (Ed25519 over exactly these bytes).
  EXPECT_TRUE(ed25519_verify(key.public_key(), bytes,
                             base64_decode(doc["signature"]["value"].get<std::string>(), "value")));
}

TEST(Signature, AnyAlteredDigitOfTheFileFails) {
  const auto key = StationKey::generate();
  const std::string text = signed_certificate(key).dump(1);
  int altered = 0;
  for (std::size_t i = 0; i < text.size(); ++i) {
    if (text[i] < '0' || text[i] > '9') continue;
    std::string t = text;
    t[i] = static_cast<char>('0' + (text[i] - '0' + 1) % 10);
    ++altered;
    bool failed = false;
    try {
      failed = !verify_signature(parse_certificate(t)).valid;
    } catch (const CertificateError&) {
      failed = true;  // malformed (e.g. base64 of the signature, a leading zero) also fails
    }
    EXPECT_TRUE(failed) << "digit " << i << " altered: ..." << t.substr(i > 30 ? i - 30 : 0, 60) << "...";
  }
  EXPECT_GT(altered, 400);
}

TEST(Signature, EachNumericFieldChangedByOneUlpFails) {
  const auto key = StationKey::generate();
  const json doc = signed_certificate(key);
  int fields = 0;
  std::function<void(json&, const std::function<void()>&)> walk = [&](json& node,
                                                                      const std::function<void()>& check) {
    if (node.is_object() || node.is_array()) {
      for (auto& child : node) walk(child, check);
    } else if (node.is_number()) {
      const json saved = node;
      if (node.is_number_float())
        node = std::nextafter(node.get<double>(), 1e300);
      else
        node = node.get<std::int64_t>() + 1;
      check();
      node = saved;
      ++fields;
    }
  };
  json copy = doc;
  walk(copy, [&] { EXPECT_FALSE(verifies(copy)) << copy.dump(); });
  EXPECT_GT(fields, 40);
  EXPECT_TRUE(verifies(copy));  // restored
}

TEST(Signature, StringEditsAndRemovedOrAddedMembersFail) {
  const auto key = StationKey::generate();
  const json doc = signed_certificate(key);
  json a = doc;
  a["results"][0]["verdict"] = "pass";
  a["results"][3]["verdict"] = "pass";
  EXPECT_FALSE(verifies(a));
  json b = doc;
  b["results"][0].erase("upper_limit");
  EXPECT_FALSE(verifies(b));
  json c = doc;
  c["note"] = "added later";
  EXPECT_FALSE(verifies(c));
  json d = doc;
  d["virtual_rig"] = false;
  EXPECT_FALSE(verifies(d));
}

TEST(Signature, AnotherKeyFails) {
  const auto station = StationKey::generate(), other = StationKey::generate();
  json doc = signed_certificate(station);
  // The block's key replaced by another: the signature no longer matches.
  json swapped = doc;
  const auto pub = other.public_key();
  swapped["signature"]["public_key"] = base64_encode({reinterpret_cast<const char*>(pub.data()), pub.size()});
  const auto c1 = verify_signature(swapped);
  EXPECT_FALSE(c1.valid);
  EXPECT_NE(c1.message.find("signature invalid"), std::string::npos) << c1.message;
  // Re-signed by another key: valid by itself, refused against the station's pinned key.
  const json resigned = sign_document(doc, other);
  EXPECT_TRUE(verifies(resigned));
  const auto c2 = verify_signature(resigned, station.public_key());
  EXPECT_FALSE(c2.valid);
  EXPECT_NE(c2.message.find("another key"), std::string::npos) << c2.message;
}

TEST(Signature, MalformedInputsGiveClearErrors) {
  const auto key = StationKey::generate();
  const json doc = signed_certificate(key);
  auto message = [](const json& d) {
    try {
      verify_signature(d);
    } catch (const CertificateError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  json a = doc;
  a.erase("signature");
  EXPECT_NE(message(a).find("signature: missing"), std::string::npos) << message(a);
  json b = doc;
  b["signature"]["algorithm"] = "RSA";
  EXPECT_NE(message(b).find("signature.algorithm: must be Ed25519"), std::string::npos) << message(b);
  json c = doc;
  c["signature"]["value"] = "!!!!";
  EXPECT_NE(message(c).find("signature.value: not base64"), std::string::npos) << message(c);
  json d = doc;
  d["signature"]["public_key"] = base64_encode("short");
  EXPECT_NE(message(d).find("signature.public_key: must be 32 bytes"), std::string::npos) << message(d);
  json e = doc;
  e["signature"]["value"] = 12;
  EXPECT_NE(message(e).find("signature.value: missing or not a string"), std::string::npos) << message(e);
  EXPECT_NE(message(json::array()).find("must be a JSON object"), std::string::npos);
  try {
    parse_certificate("{\"certificate_id\": 1,");
    FAIL();
  } catch (const CertificateError& err) {
    EXPECT_NE(std::string(err.what()).find("malformed certificate JSON"), std::string::npos) << err.what();
  }
}

}  // namespace
}  // namespace fogrig::certificate
