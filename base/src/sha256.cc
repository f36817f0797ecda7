#include "lostplot/base/sha256.h"

#include <openssl/evp.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>

namespace lostplot {
namespace {

struct DigestContext {
  EVP_MD_CTX* ctx = EVP_MD_CTX_new();
  ~DigestContext() { EVP_MD_CTX_free(ctx); }
};

std::string Hex(const unsigned char* digest, unsigned int length) {
  static const char* kHex = "0123456789abcdef";
  std::string out;
  out.reserve(2 * length);
  for (unsigned int i = 0; i < length; ++i) {
    out += kHex[digest[i] >> 4];
    out += kHex[digest[i] & 15];
  }
  return out;
}

}  // namespace

std::string Sha256Hex(std::string_view data) {
  DigestContext d;
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int length = 0;
  EVP_DigestInit_ex(d.ctx, EVP_sha256(), nullptr);
  EVP_DigestUpdate(d.ctx, data.data(), data.size());
  EVP_DigestFinal_ex(d.ctx, digest, &length);
  return Hex(digest, length);
}

Status Sha256File(const std::string& path, std::string* hex) {
  std::unique_ptr<FILE, int (*)(FILE*)> file(std::fopen(path.c_str(), "rb"),
                                            &std::fclose);
  if (!file) {
    return Status::Input(path + ": cannot open: " + std::strerror(errno));
  }
  DigestContext d;
  if (d.ctx == nullptr || EVP_DigestInit_ex(d.ctx, EVP_sha256(), nullptr) != 1) {
    return Status::Input(path + ": SHA-256 is not available");
  }
  char buffer[1 << 16];
  std::size_t got;
  while ((got = std::fread(buffer, 1, sizeof(buffer), file.get())) > 0) {
    EVP_DigestUpdate(d.ctx, buffer, got);
  }
  if (std::ferror(file.get())) {
    return Status::Input(path + ": read error: " + std::strerror(errno));
  }
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int length = 0;
  EVP_DigestFinal_ex(d.ctx, digest, &length);
  *hex = Hex(digest, length);
  return Status::Ok();
}

}  // namespace lostplot
