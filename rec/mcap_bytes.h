// mcap_bytes: the MCAP specification's little-endian primitives — writing integers,
// uint32-length-prefixed strings and record headers, and a bounds-checked reading cursor.
#pragma once

#include <cstdint>
#include <string>

namespace bipedlab::rec::mcap_bytes {

inline void put(std::string& s, std::uint64_t v, int bytes) {
  for (int i = 0; i < bytes; ++i) s.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}
inline void put_str(std::string& s, const std::string& v) {
  put(s, v.size(), 4);
  s += v;
}
// opcode and the uint64 record length
inline std::string op_len(std::uint8_t op, std::uint64_t len) {
  std::string s(1, static_cast<char>(op));
  put(s, len, 8);
  return s;
}

// reads b[p, end); any read past `end` clears `ok` and returns zeros / empty strings
struct Cursor {
  const std::string& b;
  std::size_t p, end;
  bool ok = true;
  std::uint64_t u(int bytes) {
    if (!ok || p + static_cast<std::size_t>(bytes) > end) {
      ok = false;
      return 0;
    }
    std::uint64_t v = 0;
    for (int i = 0; i < bytes; ++i)
      v |= std::uint64_t(static_cast<unsigned char>(b[p + static_cast<std::size_t>(i)])) << (8 * i);
    p += static_cast<std::size_t>(bytes);
    return v;
  }
  // a string or bytes field with a `len_bytes`-byte length prefix (4; 8 for a chunk's records)
  std::string str(int len_bytes = 4) {
    const std::uint64_t n = u(len_bytes);
    if (!ok || n > end - p) {
      ok = false;
      return {};
    }
    std::string s = b.substr(p, n);
    p += n;
    return s;
  }
};

}  // namespace bipedlab::rec::mcap_bytes
