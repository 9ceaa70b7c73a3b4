// SHA-256 (FIPS 180-4) of a byte range as 64 lowercase hex digits, via OpenSSL's libcrypto.
#pragma once
#include <cstddef>
#include <string>

namespace td::engine::runtime {

std::string sha256Hex(const void* data, size_t size);
inline std::string sha256Hex(const std::string& s) { return sha256Hex(s.data(), s.size()); }

}  // namespace td::engine::runtime
