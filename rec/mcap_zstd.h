// mcap_zstd: zstd compression of MCAP chunks (Debian's libzstd), one reused context per writer
#pragma once

#include <cstdint>
#include <string>

namespace bipedlab::rec {

class ChunkCompressor {
 public:
  explicit ChunkCompressor(int level);
  ~ChunkCompressor();
  ChunkCompressor(const ChunkCompressor&) = delete;
  ChunkCompressor& operator=(const ChunkCompressor&) = delete;
  // one zstd frame holding `data`; throws std::runtime_error with zstd's message
  std::string compress(const std::string& data);

 private:
  void* ctx_;
  int level_;
};

// the bytes of a zstd frame that must decompress to exactly `size` bytes; false (and `why`)
// when it does not
bool zstd_decompress(const std::string& frame, std::uint64_t size, std::string& out,
                     std::string& why);

}  // namespace bipedlab::rec
