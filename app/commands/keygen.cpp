// fogrig keygen --out KEY.pem [--force]
//
// Makes the station's Ed25519 signing key (certificate/signature.hpp): KEY.pem, the private key
// (PKCS#8 PEM, mode 0600), and KEY.pub.pem, its public key (SubjectPublicKeyInfo PEM), the one
// to publish so that certificates can be checked against it (`fogrig verify --public-key`).
// ("KEY.pem" → "KEY.pub.pem"; a name without ".pem" gets ".pub.pem" appended.) Refuses to
// overwrite either file unless --force.
#include <fcntl.h>
#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <iostream>

#include "app/commands/registry.hpp"
#include "certificate/signature.hpp"
#include "core/sha256.hpp"

namespace fogrig::app {
namespace {

std::string public_path_for(const std::string& out) {
  const std::string ext = ".pem";
  if (out.size() > ext.size() && out.compare(out.size() - ext.size(), ext.size(), ext) == 0)
    return out.substr(0, out.size() - ext.size()) + ".pub.pem";
  return out + ".pub.pem";
}

// Writes text to path with `mode`, created anew unless force (then replaced, mode reset).
void write_key_file(const std::string& path, const std::string& text, mode_t mode, bool force) {
  const int flags = O_WRONLY | O_CREAT | O_CLOEXEC | (force ? O_TRUNC : O_EXCL);
  const int fd = ::open(path.c_str(), flags, mode);
  if (fd < 0) {
    if (errno == EEXIST) throw CommandError(path + ": exists (give --force to replace the station key)");
    throw CommandError(path + ": cannot create: " + std::strerror(errno));
  }
  bool ok = ::fchmod(fd, mode) == 0;
  std::size_t done = 0;
  while (ok && done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n <= 0)
      ok = false;
    else
      done += static_cast<std::size_t>(n);
  }
  ok = ::fsync(fd) == 0 && ok;
  const int err = errno;
  ::close(fd);
  if (!ok) throw CommandError(path + ": cannot write: " + std::strerror(err));
}

int keygen(const std::string& out, bool force) {
  const std::string pub = public_path_for(out);
  if (!force)
    for (const auto& p : {out, pub})
      if (std::filesystem::exists(p))
        throw CommandError(p + ": exists (give --force to replace the station key)");
  const auto key = certificate::StationKey::generate();
  write_key_file(out, key.private_pem(), 0600, force);
  write_key_file(pub, key.public_pem(), 0644, force);
  const auto raw = key.public_key();
  const std::string fp = core::sha256_hex({reinterpret_cast<const char*>(raw.data()), raw.size()});
  std::cout << fmt::format("station key written: {} (private, mode 0600) and {} (public)\n", out, pub)
            << fmt::format("public key fingerprint (SHA-256 of the raw key): {}\n", fp);
  return 0;
}

CommandAction setup_keygen(CLI::App& sub) {
  struct Opts {
    std::string out;
    bool force = false;
  };
  auto o = std::make_shared<Opts>();
  sub.add_option("--out", o->out, "private key file to write (PEM); the public key goes to <name>.pub.pem")
      ->required();
  sub.add_flag("--force", o->force, "replace existing key files");
  return [o] { return keygen(o->out, o->force); };
}

FOGRIG_COMMAND("keygen", "Make the station's Ed25519 key that signs acceptance certificates", setup_keygen);

}  // namespace
}  // namespace fogrig::app
