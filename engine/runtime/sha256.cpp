// SHA-256 through OpenSSL's EVP interface (hardware SHA extensions where the CPU has them).
#include "engine/runtime/sha256.hpp"

#include <openssl/evp.h>

#include <memory>

#include "engine/core/error.hpp"

namespace td::engine::runtime {

std::string sha256Hex(const void* data, size_t size) {
  std::unique_ptr<EVP_MD_CTX, void (*)(EVP_MD_CTX*)> ctx(EVP_MD_CTX_new(), EVP_MD_CTX_free);
  unsigned char md[EVP_MAX_MD_SIZE];
  unsigned int len = 0;
  if (!ctx || EVP_DigestInit_ex(ctx.get(), EVP_sha256(), nullptr) != 1 ||
      EVP_DigestUpdate(ctx.get(), data, size) != 1 || EVP_DigestFinal_ex(ctx.get(), md, &len) != 1 || len != 32)
    throw Error("SHA-256: OpenSSL digest failed");
  static const char* hex = "0123456789abcdef";
  std::string out(64, '0');
  for (unsigned i = 0; i < 32; ++i) out[2 * i] = hex[md[i] >> 4], out[2 * i + 1] = hex[md[i] & 15];
  return out;
}

}  // namespace td::engine::runtime
