// SHA-256 of bytes and files, with OpenSSL's libcrypto opened with dlopen on
// the first digest, not linked: only the commands that record or check a
// file's hash (calibrate, tune, verify) use it, and its loading would
// otherwise cost every hsd process's start-up.
#include "hsd/model/file_hash.h"

#include <openssl/evp.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <memory>
#include <stdexcept>
#include <string>

#include "hsd/model/internal/shared_library.h"

namespace hsd {
namespace {

// The libcrypto functions the digests call.
struct Crypto {
  decltype(&EVP_sha256) sha256 = nullptr;
  decltype(&EVP_Digest) digest = nullptr;
  decltype(&EVP_MD_CTX_new) ctx_new = nullptr;
  decltype(&EVP_MD_CTX_free) ctx_free = nullptr;
  decltype(&EVP_DigestInit_ex) init = nullptr;
  decltype(&EVP_DigestUpdate) update = nullptr;
  decltype(&EVP_DigestFinal_ex) finish = nullptr;
  // Empty when every function resolved; else what dlopen or dlsym said.
  std::string error;
};

// The loaded functions; throws when libcrypto cannot be opened.
const Crypto& Api() {
  static const Crypto api = [] {
    Crypto c;
    internal::SharedLibrary lib(HSD_CRYPTO_SONAME);
    lib.Resolve("EVP_sha256", &c.sha256);
    lib.Resolve("EVP_Digest", &c.digest);
    lib.Resolve("EVP_MD_CTX_new", &c.ctx_new);
    lib.Resolve("EVP_MD_CTX_free", &c.ctx_free);
    lib.Resolve("EVP_DigestInit_ex", &c.init);
    lib.Resolve("EVP_DigestUpdate", &c.update);
    lib.Resolve("EVP_DigestFinal_ex", &c.finish);
    c.error = lib.error();
    return c;
  }();
  if (!api.error.empty()) {
    throw std::runtime_error("SHA-256 failed: cannot load libcrypto (" +
                             api.error + ")");
  }
  return api;
}

struct DigestContext {
  explicit DigestContext(const Crypto& c) : api(c), ctx(c.ctx_new()) {}
  ~DigestContext() { api.ctx_free(ctx); }
  DigestContext(const DigestContext&) = delete;
  DigestContext& operator=(const DigestContext&) = delete;
  const Crypto& api;
  EVP_MD_CTX* ctx;
};

std::string Hex(const unsigned char* digest, unsigned int n) {
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out(2 * n, '0');
  for (unsigned int i = 0; i < n; ++i) {
    out[2 * i] = kHex[digest[i] >> 4];
    out[2 * i + 1] = kHex[digest[i] & 15];
  }
  return out;
}

}  // namespace

std::string Sha256Hex(std::string_view bytes) {
  const Crypto& c = Api();
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int n = 0;
  if (c.digest(bytes.data(), bytes.size(), digest, &n, c.sha256(), nullptr) !=
      1) {
    throw std::runtime_error("SHA-256 failed");
  }
  return Hex(digest, n);
}

std::string Sha256File(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    throw std::runtime_error(path + ": cannot open: " + std::strerror(errno));
  }
  const Crypto& c = Api();
  DigestContext d(c);
  if (d.ctx == nullptr || c.init(d.ctx, c.sha256(), nullptr) != 1) {
    throw std::runtime_error("SHA-256 failed");
  }
  char buf[1 << 16];
  while (in) {
    in.read(buf, sizeof buf);
    if (in.gcount() > 0 &&
        c.update(d.ctx, buf, static_cast<std::size_t>(in.gcount())) != 1) {
      throw std::runtime_error("SHA-256 failed");
    }
  }
  if (in.bad()) throw std::runtime_error(path + ": read error");
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int n = 0;
  if (c.finish(d.ctx, digest, &n) != 1) {
    throw std::runtime_error("SHA-256 failed");
  }
  return Hex(digest, n);
}

}  // namespace hsd
