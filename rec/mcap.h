// mcap: a small writer of MCAP files (https://mcap.dev/spec, major version 0) — unchunked,
// with a summary section (Schema, Channel and Statistics groups), Summary Offsets, a Data End
// CRC and a summary CRC — and a structural checker of such files. Debian packages no MCAP
// library; this follows the specification's record layouts.
#pragma once

#include <cstdint>
#include <fstream>
#include <map>
#include <string>
#include <vector>

namespace bipedlab::rec {

constexpr char kMcapMagic[8] = {'\x89', 'M', 'C', 'A', 'P', '0', '\r', '\n'};

namespace mcap_op {
constexpr std::uint8_t kHeader = 0x01, kFooter = 0x02, kSchema = 0x03, kChannel = 0x04,
                       kMessage = 0x05, kStatistics = 0x0B, kSummaryOffset = 0x0E, kDataEnd = 0x0F;
}

class McapWriter {
 public:
  // creates `path` and writes the magic and Header; throws std::runtime_error
  McapWriter(const std::string& path, const std::string& profile, const std::string& library);
  ~McapWriter();
  // a Schema record (written at once); returns its id (1, 2, ...)
  std::uint16_t add_schema(const std::string& name, const std::string& encoding,
                           const std::string& data);
  // a Channel record (written at once); returns its id (0, 1, ...)
  std::uint16_t add_channel(std::uint16_t schema_id, const std::string& topic,
                            const std::string& message_encoding,
                            const std::map<std::string, std::string>& metadata = {});
  // a Message record; times in ns
  void message(std::uint16_t channel, std::uint64_t log_time, std::uint64_t publish_time,
               const std::string& data);
  // Data End, the summary, the summary offsets, Footer and magic; throws std::runtime_error
  // when the file could not be written
  void close();
  std::uint64_t messages() const { return message_count_; }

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
  void raw(const std::string& bytes);
  void record(std::uint8_t op, const std::string& body);
  static std::string schema_body(const Schema& s);
  static std::string channel_body(const Channel& c);

  std::string path_;
  std::ofstream out_;
  std::uint64_t offset_ = 0;
  std::uint32_t crc_ = 0;  // of every byte written so far (data section, then summary)
  std::vector<Schema> schemas_;
  std::vector<Channel> channels_;
  std::map<std::uint16_t, std::uint64_t> channel_counts_;
  std::vector<std::uint32_t> sequence_;
  std::uint64_t message_count_ = 0, start_time_ = 0, end_time_ = 0;
  bool closed_ = false;
};

// what check_mcap found
struct McapCheck {
  bool ok = false;
  std::string error;                              // the first structural problem, "" when ok
  std::map<std::uint8_t, std::uint64_t> records;  // count per opcode, data and summary
  std::map<std::uint16_t, std::string> topics;    // channel id → topic
  std::map<std::uint16_t, std::string> schemas;   // schema id → schema data
  std::map<std::uint16_t, std::uint16_t> channel_schema;
  std::map<std::uint16_t, std::uint64_t> messages;  // per channel
  std::uint64_t message_count = 0;
  bool data_crc_checked = false, summary_crc_checked = false;
};

// reads the whole file and checks its structure: the magic at both ends, every record's length
// within the file and its section, the Header first and the Footer last, Data End's CRC, the
// Footer's summary CRC and offsets, each Summary Offset pointing at a group of records of its
// opcode, the Statistics counts, channels referring to known schemas and messages to known
// channels, and (encoding "json") every message a JSON document. Never throws.
McapCheck check_mcap(const std::string& path);

}  // namespace bipedlab::rec
