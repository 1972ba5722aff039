// mcap_check: a structural checker of MCAP files as rec/mcap.h writes them (chunked, zstd or
// uncompressed, indexed, with a summary) and of unchunked ones, for the tests and the export's
// self-check.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>

namespace bipedlab::rec {

// what check_mcap found
struct McapCheck {
  bool ok = false;
  std::string error;                               // the first structural problem, "" when ok
  std::map<std::uint8_t, std::uint64_t> records;   // count per opcode, top level (not in chunks)
  std::map<std::uint16_t, std::string> topics;     // channel id → topic
  std::map<std::uint16_t, std::string> encodings;  // channel id → message encoding
  std::map<std::uint16_t, std::string> schemas;    // schema id → schema data
  std::map<std::uint16_t, std::string> schema_names;
  std::map<std::uint16_t, std::uint16_t> channel_schema;
  std::map<std::uint16_t, std::uint64_t> messages;  // per channel
  std::map<std::string, std::string> attachments;   // name → data
  std::uint64_t message_count = 0, chunks = 0, compressed_chunks = 0, indexed_messages = 0;
  bool data_crc_checked = false, summary_crc_checked = false;
};

// called for each message, in file order
using McapMessageFn =
    std::function<void(const std::string& topic, std::uint64_t log_time, const std::string& data)>;

// reads the whole file and checks its structure: the magic at both ends, every record's length
// within the file, its section and its chunk, the Header first and the Footer last, Data End's
// CRC, each chunk's size and CRC after decompression, each Message Index entry pointing at a
// message of its channel and time in the chunk before it, the Footer's summary CRC and offsets,
// each Summary Offset pointing at a group of records of its opcode, each Chunk, Attachment and
// Metadata Index pointing at its record, the Statistics counts, channels referring to known
// schemas and messages to known channels, and every message decoding: encoding "json" a JSON
// document, "protobuf" a message of its schema's FileDescriptorSet. Never throws.
McapCheck check_mcap(const std::string& path, const McapMessageFn& on_message = nullptr);

}  // namespace bipedlab::rec
