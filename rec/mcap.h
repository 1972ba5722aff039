// mcap: a writer of MCAP files (https://mcap.dev/spec, major version 0) as the ecosystem's
// writers make them: Schema, Channel and Message records in Chunks (zstd-compressed or not),
// a Message Index per channel after each Chunk, Attachments and Metadata, and a summary
// section (Schemas, Channels, Statistics, Chunk Indexes, Attachment and Metadata Indexes) with
// Summary Offsets, so that indexed readers open the file and seek in it. Debian packages no
// MCAP library; this follows the specification's record layouts (rec/mcap_check.h reads them).
#pragma once

#include <cstdint>
#include <fstream>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace bipedlab::rec {

constexpr char kMcapMagic[8] = {'\x89', 'M', 'C', 'A', 'P', '0', '\r', '\n'};

namespace mcap_op {
constexpr std::uint8_t kHeader = 0x01, kFooter = 0x02, kSchema = 0x03, kChannel = 0x04,
                       kMessage = 0x05, kChunk = 0x06, kMessageIndex = 0x07, kChunkIndex = 0x08,
                       kAttachment = 0x09, kAttachmentIndex = 0x0A, kStatistics = 0x0B,
                       kMetadata = 0x0C, kMetadataIndex = 0x0D, kSummaryOffset = 0x0E,
                       kDataEnd = 0x0F;
}

struct McapOptions {
  std::string compression = "zstd";      // "zstd" or "" (chunks stored uncompressed)
  std::size_t chunk_size = 1024 * 1024;  // uncompressed bytes of records per chunk (about)
  int zstd_level = 3;
};

class ChunkCompressor;  // rec/mcap_zstd.h

class McapWriter {
 public:
  // creates `path` and writes the magic and Header; throws std::runtime_error (a bad option:
  // std::invalid_argument)
  McapWriter(const std::string& path, const std::string& profile, const std::string& library,
             const McapOptions& options = {});
  ~McapWriter();
  McapWriter(const McapWriter&) = delete;
  McapWriter& operator=(const McapWriter&) = delete;

  // a Schema (into the current chunk and the summary); returns its id (1, 2, ...)
  std::uint16_t add_schema(const std::string& name, const std::string& encoding,
                           const std::string& data);
  // a Channel (into the current chunk and the summary); returns its id (0, 1, ...)
  std::uint16_t add_channel(std::uint16_t schema_id, const std::string& topic,
                            const std::string& message_encoding,
                            const std::map<std::string, std::string>& metadata = {});
  // a Message record in the current chunk; times in ns
  void message(std::uint16_t channel, std::uint64_t log_time, std::uint64_t publish_time,
               const std::string& data);
  // an Attachment (between chunks) and a Metadata record
  void attachment(const std::string& name, const std::string& media_type, std::uint64_t log_time,
                  const std::string& data);
  void metadata(const std::string& name, const std::map<std::string, std::string>& entries);
  // the last chunk, Data End, the summary, the summary offsets, Footer and magic; throws
  // std::runtime_error when the file could not be written
  void close();
  std::uint64_t messages() const { return message_count_; }
  std::uint64_t chunks() const { return chunk_indexes_.size(); }

 private:
  struct Schema {
    std::uint16_t id;
    std::string name, encoding, data;
  };
  struct Channel {
    std::uint16_t id, schema;
    std::string topic, encoding;
    std::map<std::string, std::string> metadata;
  };
  // the chunk being filled: its records and, per channel, (log time, offset) of its messages
  struct OpenChunk {
    std::string records;
    std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>> index;
    std::uint64_t start = 0, end = 0;
    bool any_message = false;
  };
  void raw(const std::string& bytes);
  void record(std::uint8_t op, const std::string& body);
  void chunk_record(std::uint8_t op, const std::string& body);
  void flush_chunk();
  std::string message_indexes(std::uint64_t chunk_end, std::map<std::uint16_t, std::uint64_t>& at);
  void write_summary();
  static std::string schema_body(const Schema& s);
  static std::string channel_body(const Channel& c);

  std::string path_;
  McapOptions options_;
  std::ofstream out_;
  std::unique_ptr<ChunkCompressor> compressor_;
  std::uint64_t offset_ = 0;
  std::uint32_t crc_ = 0;  // of every byte written so far (data section, then summary)
  std::vector<Schema> schemas_;
  std::vector<Channel> channels_;
  std::map<std::uint16_t, std::uint64_t> channel_counts_;
  std::vector<std::uint32_t> sequence_;
  OpenChunk chunk_;
  std::vector<std::string> chunk_indexes_, attachment_indexes_, metadata_indexes_;
  std::uint64_t message_count_ = 0, start_time_ = 0, end_time_ = 0;
  bool closed_ = false;
};

}  // namespace bipedlab::rec
