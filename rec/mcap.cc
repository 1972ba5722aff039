#include "rec/mcap.h"

#include <stdexcept>

#include "rec/mcap_bytes.h"
#include "rec/mcap_zstd.h"
#include "rec/session_log.h"

namespace bipedlab::rec {

using mcap_bytes::op_len;
using mcap_bytes::put;
using mcap_bytes::put_str;

McapWriter::McapWriter(const std::string& path, const std::string& profile,
                       const std::string& library, const McapOptions& options)
    : path_(path), options_(options) {
  if (options_.compression != "zstd" && !options_.compression.empty())
    throw std::invalid_argument("MCAP compression '" + options_.compression +
                                "' (expected zstd or none)");
  if (options_.compression == "zstd")
    compressor_ = std::make_unique<ChunkCompressor>(options_.zstd_level);
  out_.open(path, std::ios::binary | std::ios::trunc);
  if (!out_) throw std::runtime_error("cannot create " + path);
  raw(std::string(kMcapMagic, 8));
  std::string h;
  put_str(h, profile);
  put_str(h, library);
  record(mcap_op::kHeader, h);
}

McapWriter::~McapWriter() {
  if (!closed_) {
    try {
      close();
    } catch (...) {
    }
  }
}

void McapWriter::raw(const std::string& bytes) {
  out_.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  crc_ = crc32(bytes.data(), bytes.size(), crc_);
  offset_ += bytes.size();
}

void McapWriter::record(std::uint8_t op, const std::string& body) {
  raw(op_len(op, body.size()));
  raw(body);
}

void McapWriter::chunk_record(std::uint8_t op, const std::string& body) {
  chunk_.records += op_len(op, body.size());
  chunk_.records += body;
}

std::string McapWriter::schema_body(const Schema& s) {
  std::string b;
  put(b, s.id, 2);
  put_str(b, s.name);
  put_str(b, s.encoding);
  put_str(b, s.data);  // uint32 length-prefixed bytes
  return b;
}

std::string McapWriter::channel_body(const Channel& c) {
  std::string b;
  put(b, c.id, 2);
  put(b, c.schema, 2);
  put_str(b, c.topic);
  put_str(b, c.encoding);
  std::string map;
  for (const auto& [k, v] : c.metadata) {
    put_str(map, k);
    put_str(map, v);
  }
  put_str(b, map);  // Map<string, string>: uint32 byte length, then the entries
  return b;
}

std::uint16_t McapWriter::add_schema(const std::string& name, const std::string& encoding,
                                     const std::string& data) {
  Schema s{static_cast<std::uint16_t>(schemas_.size() + 1), name, encoding, data};
  chunk_record(mcap_op::kSchema, schema_body(s));
  schemas_.push_back(s);
  return s.id;
}

std::uint16_t McapWriter::add_channel(std::uint16_t schema_id, const std::string& topic,
                                      const std::string& message_encoding,
                                      const std::map<std::string, std::string>& metadata) {
  Channel c{static_cast<std::uint16_t>(channels_.size()), schema_id, topic, message_encoding,
            metadata};
  chunk_record(mcap_op::kChannel, channel_body(c));
  channels_.push_back(c);
  sequence_.push_back(0);
  return c.id;
}

void McapWriter::message(std::uint16_t channel, std::uint64_t log_time, std::uint64_t publish_time,
                         const std::string& data) {
  if (channel >= channels_.size()) throw std::logic_error("mcap: unknown channel");
  chunk_.index[channel].emplace_back(log_time, chunk_.records.size());
  std::string h = op_len(mcap_op::kMessage, 22 + data.size());
  put(h, channel, 2);
  put(h, sequence_[channel]++, 4);
  put(h, log_time, 8);
  put(h, publish_time, 8);
  chunk_.records += h;
  chunk_.records += data;
  if (!chunk_.any_message || log_time < chunk_.start) chunk_.start = log_time;
  if (!chunk_.any_message || log_time > chunk_.end) chunk_.end = log_time;
  chunk_.any_message = true;
  ++channel_counts_[channel];
  if (message_count_ == 0 || log_time < start_time_) start_time_ = log_time;
  if (message_count_ == 0 || log_time > end_time_) end_time_ = log_time;
  ++message_count_;
  if (chunk_.records.size() >= options_.chunk_size) flush_chunk();
}

// the Message Index records of the chunk just written, and where each starts
std::string McapWriter::message_indexes(std::uint64_t chunk_end,
                                        std::map<std::uint16_t, std::uint64_t>& at) {
  std::string all;
  for (const auto& [ch, entries] : chunk_.index) {
    std::string b;
    put(b, ch, 2);
    put(b, entries.size() * 16, 4);
    for (const auto& [t, off] : entries) {
      put(b, t, 8);
      put(b, off, 8);
    }
    at[ch] = chunk_end + all.size();
    all += op_len(mcap_op::kMessageIndex, b.size());
    all += b;
  }
  return all;
}

void McapWriter::flush_chunk() {
  if (chunk_.records.empty()) return;
  const std::string& plain = chunk_.records;
  const std::string packed = compressor_ ? compressor_->compress(plain) : std::string();
  const std::string& stored = compressor_ ? packed : plain;
  std::string b;
  put(b, chunk_.start, 8);
  put(b, chunk_.end, 8);
  put(b, plain.size(), 8);
  put(b, crc32(plain.data(), plain.size()), 4);
  put_str(b, options_.compression);
  put(b, stored.size(), 8);
  const std::uint64_t chunk_start = offset_;
  raw(op_len(mcap_op::kChunk, b.size() + stored.size()));
  raw(b);
  raw(stored);
  const std::uint64_t chunk_length = offset_ - chunk_start;
  std::map<std::uint16_t, std::uint64_t> at;
  const std::string indexes = message_indexes(offset_, at);
  raw(indexes);
  std::string ci;
  put(ci, chunk_.start, 8);
  put(ci, chunk_.end, 8);
  put(ci, chunk_start, 8);
  put(ci, chunk_length, 8);
  std::string offsets;
  for (const auto& [ch, off] : at) {
    put(offsets, ch, 2);
    put(offsets, off, 8);
  }
  put_str(ci, offsets);  // Map<uint16, uint64>
  put(ci, indexes.size(), 8);
  put_str(ci, options_.compression);
  put(ci, stored.size(), 8);
  put(ci, plain.size(), 8);
  chunk_indexes_.push_back(ci);
  chunk_ = OpenChunk{};
}

void McapWriter::attachment(const std::string& name, const std::string& media_type,
                            std::uint64_t log_time, const std::string& data) {
  flush_chunk();  // attachments stand between chunks
  std::string b;
  put(b, log_time, 8);
  put(b, log_time, 8);  // create_time
  put_str(b, name);
  put_str(b, media_type);
  put(b, data.size(), 8);
  b += data;
  put(b, crc32(b.data(), b.size()), 4);
  const std::uint64_t start = offset_;
  record(mcap_op::kAttachment, b);
  std::string ai;
  put(ai, start, 8);
  put(ai, offset_ - start, 8);
  put(ai, log_time, 8);
  put(ai, log_time, 8);
  put(ai, data.size(), 8);
  put_str(ai, name);
  put_str(ai, media_type);
  attachment_indexes_.push_back(ai);
}

void McapWriter::metadata(const std::string& name,
                          const std::map<std::string, std::string>& entries) {
  flush_chunk();
  std::string b;
  put_str(b, name);
  std::string map;
  for (const auto& [k, v] : entries) {
    put_str(map, k);
    put_str(map, v);
  }
  put_str(b, map);
  const std::uint64_t start = offset_;
  record(mcap_op::kMetadata, b);
  std::string mi;
  put(mi, start, 8);
  put(mi, offset_ - start, 8);
  put_str(mi, name);
  metadata_indexes_.push_back(mi);
}

// the summary section, grouped by opcode, its Summary Offsets and the Footer; the summary CRC
// runs from the summary's first byte through the Footer's summary_offset_start field
void McapWriter::write_summary() {
  const std::uint64_t summary_start = offset_;
  crc_ = 0;
  struct Group {
    std::uint8_t op;
    std::uint64_t start, length;
  };
  std::vector<Group> groups;
  auto group = [&](std::uint8_t op, const std::vector<std::string>& bodies) {
    if (bodies.empty()) return;
    const std::uint64_t start = offset_;
    for (const auto& b : bodies) record(op, b);
    groups.push_back({op, start, offset_ - start});
  };
  std::vector<std::string> bodies;
  for (const auto& s : schemas_) bodies.push_back(schema_body(s));
  group(mcap_op::kSchema, bodies);
  bodies.clear();
  for (const auto& c : channels_) bodies.push_back(channel_body(c));
  group(mcap_op::kChannel, bodies);
  std::string st;
  put(st, message_count_, 8);
  put(st, schemas_.size(), 2);
  put(st, channels_.size(), 4);
  put(st, attachment_indexes_.size(), 4);
  put(st, metadata_indexes_.size(), 4);
  put(st, chunk_indexes_.size(), 4);
  put(st, start_time_, 8);
  put(st, end_time_, 8);
  std::string counts;
  for (const auto& [id, n] : channel_counts_) {
    put(counts, id, 2);
    put(counts, n, 8);
  }
  put_str(st, counts);  // Map<uint16, uint64>
  group(mcap_op::kStatistics, {st});
  group(mcap_op::kChunkIndex, chunk_indexes_);
  group(mcap_op::kAttachmentIndex, attachment_indexes_);
  group(mcap_op::kMetadataIndex, metadata_indexes_);
  const std::uint64_t summary_offset_start = offset_;
  for (const auto& g : groups) {
    std::string so(1, static_cast<char>(g.op));
    put(so, g.start, 8);
    put(so, g.length, 8);
    record(mcap_op::kSummaryOffset, so);
  }
  std::string footer = op_len(mcap_op::kFooter, 20);
  put(footer, summary_start, 8);
  put(footer, summary_offset_start, 8);
  const std::uint32_t summary_crc = crc32(footer.data(), footer.size(), crc_);
  put(footer, summary_crc, 4);
  raw(footer);
}

void McapWriter::close() {
  if (closed_) return;
  closed_ = true;
  flush_chunk();
  std::string de;
  put(de, crc_, 4);  // Data End: the CRC of every byte before it (from the leading magic on)
  record(mcap_op::kDataEnd, de);
  write_summary();
  raw(std::string(kMcapMagic, 8));
  out_.flush();
  const bool good = out_.good();
  out_.close();
  if (!good || out_.fail()) throw std::runtime_error("cannot write " + path_);
}

}  // namespace bipedlab::rec
