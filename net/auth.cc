#include "net/auth.h"

#include <openssl/crypto.h>
#include <openssl/evp.h>
#include <openssl/hmac.h>
#include <openssl/rand.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace bipedlab::net {

namespace {
std::string to_hex(const std::string& bytes) {
  static const char* d = "0123456789abcdef";
  std::string out;
  for (char ch : bytes) {
    const auto c = static_cast<unsigned char>(ch);
    out += d[c >> 4];
    out += d[c & 15];
  }
  return out;
}

int hex_digit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

void make_dirs(const std::string& dir) {
  std::string cur;
  std::stringstream ss(dir);
  std::string part;
  if (!dir.empty() && dir[0] == '/') cur = "/";
  while (std::getline(ss, part, '/')) {
    if (part.empty()) continue;
    cur += part + "/";
    if (mkdir(cur.c_str(), 0700) != 0 && errno != EEXIST)
      throw std::runtime_error(cur + ": cannot create directory: " + std::strerror(errno));
  }
}
}  // namespace

std::string default_key_path() {
  const char* xdg = std::getenv("XDG_CONFIG_HOME");
  if (xdg && *xdg) return std::string(xdg) + "/bipedlab/key";
  const char* home = std::getenv("HOME");
  return std::string(home && *home ? home : ".") + "/.config/bipedlab/key";
}

std::string random_bytes(std::size_t n) {
  std::string out(n, '\0');
  if (RAND_bytes(reinterpret_cast<unsigned char*>(out.data()), static_cast<int>(n)) != 1)
    throw std::runtime_error("OpenSSL RAND_bytes failed");
  return out;
}

std::string load_key(const std::string& path) {
  struct stat st {};
  if (stat(path.c_str(), &st) != 0)
    throw std::runtime_error(path + ": key file: " + std::strerror(errno));
  if (st.st_mode & 077)
    throw std::runtime_error(path + ": key file is readable by group or others (chmod 600 it)");
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": key file: cannot open");
  std::string text;
  std::getline(in, text);
  while (!text.empty() && (text.back() == '\r' || text.back() == ' ')) text.pop_back();
  if (text.size() < 32 || text.size() % 2 != 0)
    throw std::runtime_error(path + ": key file: expected at least 32 hex digits on one line");
  std::string key;
  for (std::size_t i = 0; i < text.size(); i += 2) {
    int hi = hex_digit(text[i]), lo = hex_digit(text[i + 1]);
    if (hi < 0 || lo < 0)
      throw std::runtime_error(path + ": key file: not a hex digit at column " +
                               std::to_string(i + 1));
    key += static_cast<char>(hi * 16 + lo);
  }
  return key;
}

std::string load_or_create_key(const std::string& path, bool* created) {
  if (created) *created = false;
  struct stat st {};
  if (stat(path.c_str(), &st) != 0) {
    auto slash = path.rfind('/');
    if (slash != std::string::npos && slash > 0) make_dirs(path.substr(0, slash));
    // a temporary file of this process's own (processes starting together each write theirs),
    // then link(): atomic, and exactly one of them creates the key file
    const std::string tmp =
        path + ".new." + std::to_string(getpid()) + "." + to_hex(random_bytes(4));
    FILE* f = std::fopen(tmp.c_str(), "wx");
    if (!f)
      throw std::runtime_error(path + ": cannot create the key file: " + std::strerror(errno));
    chmod(tmp.c_str(), 0600);
    std::string hex = to_hex(random_bytes(32)) + "\n";
    bool ok = std::fwrite(hex.data(), 1, hex.size(), f) == hex.size();
    ok = (std::fclose(f) == 0) && ok;
    const bool linked = ok && link(tmp.c_str(), path.c_str()) == 0;
    const int link_errno = errno;
    std::remove(tmp.c_str());
    // EEXIST: another process created the key meanwhile; use theirs
    if (!ok || (!linked && link_errno != EEXIST))
      throw std::runtime_error(path + ": cannot write the key file" +
                               (ok ? std::string(": ") + std::strerror(link_errno) : ""));
    if (created) *created = linked;
  }
  return load_key(path);
}

std::string auth_hmac(const std::string& key, const std::string& nonce, std::uint64_t session_id) {
  std::string msg = nonce;
  for (int i = 0; i < 8; ++i) msg += static_cast<char>((session_id >> (8 * i)) & 0xFF);
  return hmac_sha256(key, msg);
}

std::string hmac_sha256(const std::string& key, const std::string& msg) {
  unsigned char out[EVP_MAX_MD_SIZE];
  unsigned int len = 0;
  HMAC(EVP_sha256(), key.data(), static_cast<int>(key.size()),
       reinterpret_cast<const unsigned char*>(msg.data()), msg.size(), out, &len);
  return std::string(reinterpret_cast<char*>(out), len);
}

bool equal_ct(const std::string& a, const std::string& b) {
  return a.size() == b.size() && CRYPTO_memcmp(a.data(), b.data(), a.size()) == 0;
}

}  // namespace bipedlab::net
