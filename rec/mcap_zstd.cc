#include "rec/mcap_zstd.h"

#include <zstd.h>

#include <stdexcept>

namespace bipedlab::rec {

ChunkCompressor::ChunkCompressor(int level) : ctx_(ZSTD_createCCtx()), level_(level) {
  if (!ctx_) throw std::runtime_error("zstd: cannot create a compression context");
}

ChunkCompressor::~ChunkCompressor() { ZSTD_freeCCtx(static_cast<ZSTD_CCtx*>(ctx_)); }

std::string ChunkCompressor::compress(const std::string& data) {
  std::string out(ZSTD_compressBound(data.size()), '\0');
  const std::size_t n = ZSTD_compressCCtx(static_cast<ZSTD_CCtx*>(ctx_), out.data(), out.size(),
                                          data.data(), data.size(), level_);
  if (ZSTD_isError(n)) throw std::runtime_error(std::string("zstd: ") + ZSTD_getErrorName(n));
  out.resize(n);
  return out;
}

bool zstd_decompress(const std::string& frame, std::uint64_t size, std::string& out,
                     std::string& why) {
  if (size > (std::uint64_t(1) << 32)) {
    why = "implausible uncompressed size";
    return false;
  }
  out.assign(static_cast<std::size_t>(size), '\0');
  const std::size_t n = ZSTD_decompress(out.data(), out.size(), frame.data(), frame.size());
  if (ZSTD_isError(n)) {
    why = std::string("zstd: ") + ZSTD_getErrorName(n);
    return false;
  }
  if (n != size) {
    why = "decompressed to " + std::to_string(n) + " bytes, not " + std::to_string(size);
    return false;
  }
  return true;
}

}  // namespace bipedlab::rec
