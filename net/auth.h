// auth: the shared key and the HMAC-SHA256 challenge-response (OpenSSL).
#pragma once

#include <cstdint>
#include <string>

namespace bipedlab::net {

// the default key file: $XDG_CONFIG_HOME/bipedlab/key, else ~/.config/bipedlab/key
std::string default_key_path();
// read a key file (64 hex digits = 32 bytes); throws std::runtime_error naming the file and
// the problem (missing, unreadable, malformed, readable by group/others)
std::string load_key(const std::string& path);
// load the key file, creating it first (random, mode 0600, parent directories 0700) if it
// does not exist; `created` tells whether it was
std::string load_or_create_key(const std::string& path, bool* created = nullptr);

// n cryptographically random bytes
std::string random_bytes(std::size_t n);
// HMAC-SHA256(key, message), 32 bytes
std::string hmac_sha256(const std::string& key, const std::string& message);
// HMAC-SHA256(key, nonce || session_id as 8 little-endian bytes), 32 bytes
std::string auth_hmac(const std::string& key, const std::string& nonce, std::uint64_t session_id);
// constant-time equality
bool equal_ct(const std::string& a, const std::string& b);

}  // namespace bipedlab::net
