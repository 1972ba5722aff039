#include "rec/mcap_check.h"

#include <google/protobuf/descriptor.h>
#include <google/protobuf/descriptor.pb.h>
#include <google/protobuf/dynamic_message.h>

#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>
#include <tuple>
#include <vector>

#include "rec/mcap.h"
#include "rec/mcap_bytes.h"
#include "rec/mcap_zstd.h"
#include "rec/session_log.h"

namespace bipedlab::rec {

namespace {

using mcap_bytes::Cursor;
namespace pb = google::protobuf;

std::string at(std::size_t p) { return " at byte " + std::to_string(p); }

// a protobuf schema: its FileDescriptorSet's pool and a prototype of the named message
struct ProtoSchema {
  std::unique_ptr<pb::DescriptorPool> pool;
  std::unique_ptr<pb::DynamicMessageFactory> factory;
  const pb::Message* prototype = nullptr;
};

bool load_proto(const std::string& name, const std::string& data, ProtoSchema& s) {
  pb::FileDescriptorSet set;
  if (!set.ParseFromString(data)) return false;
  s.pool = std::make_unique<pb::DescriptorPool>();
  for (const auto& f : set.file())
    if (!s.pool->BuildFile(f)) return false;
  const pb::Descriptor* d = s.pool->FindMessageTypeByName(name);
  if (!d) return false;
  s.factory = std::make_unique<pb::DynamicMessageFactory>(s.pool.get());
  s.prototype = s.factory->GetPrototype(d);
  return s.prototype != nullptr;
}

// the Statistics record, as read
struct Stats {
  bool have = false;
  std::uint64_t messages = 0, schemas = 0, channels = 0, attachments = 0, metadata = 0, chunks = 0;
  std::map<std::uint16_t, std::uint64_t> counts;
};

// a chunk as found in the data section
struct ChunkSeen {
  std::uint64_t start, length, compressed, uncompressed;
  std::string compression;
  // (channel, log time, offset in the chunk) of each message
  std::set<std::tuple<std::uint16_t, std::uint64_t, std::uint64_t>> messages;
  std::map<std::uint16_t, std::uint64_t> index_at;  // channel → its Message Index's offset
  std::uint64_t indexed = 0, index_bytes = 0;
};

// one check of one file: its bytes, what was found so far and the walk's state. Every step
// returns "" or the first structural problem
struct Checker {
  std::string b;  // the whole file
  McapCheck r;
  const McapMessageFn* on_message = nullptr;
  std::map<std::uint16_t, ProtoSchema> protos;
  std::size_t footer_at = 0;
  std::uint64_t summary_start = 0, summary_offset_start = 0;
  std::uint32_t summary_crc = 0;
  bool in_summary = false;
  std::uint64_t data_end_at = 0;
  std::uint32_t data_end_crc = 0;
  Stats stats;
  std::vector<ChunkSeen> chunks;
  std::map<std::uint64_t, std::uint64_t> attachments_at, metadata_at;  // offset → length
  std::vector<std::tuple<std::uint8_t, std::uint64_t, std::uint64_t>> offsets;
  std::map<std::uint8_t, std::pair<std::uint64_t, std::uint64_t>> summary_groups;
  std::uint8_t last_summary_op = 0;
  std::vector<std::string> chunk_index_bodies, attachment_index_bodies, metadata_index_bodies;

  std::string load(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) return "cannot open " + path;
    b.assign((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    return "";
  }

  // the magic at both ends and the Footer: the last record before the trailing magic
  std::string footer() {
    if (b.size() < 16 + 9 + 29) return "too short for an MCAP file";
    if (b.compare(0, 8, kMcapMagic, 8) != 0) return "no MCAP magic at the start";
    if (b.compare(b.size() - 8, 8, kMcapMagic, 8) != 0) return "no MCAP magic at the end";
    const std::size_t end = b.size() - 8;
    footer_at = end - 29;  // 1 + 8 + 20 bytes
    if (static_cast<std::uint8_t>(b[footer_at]) != mcap_op::kFooter)
      return "no Footer record before the trailing magic";
    Cursor fc{b, footer_at + 1, end};
    if (fc.u(8) != 20) return "Footer length is not 20";
    summary_start = fc.u(8);
    summary_offset_start = fc.u(8);
    summary_crc = static_cast<std::uint32_t>(fc.u(4));
    return "";
  }

  // every record from the Header to the Footer
  std::string walk() {
    std::size_t p = 8;
    bool first = true;
    while (p < footer_at) {
      if (p + 9 > footer_at) return "record header cut" + at(p);
      const auto op = static_cast<std::uint8_t>(b[p]);
      Cursor lc{b, p + 1, footer_at};
      const std::uint64_t len = lc.u(8);
      const std::size_t body = p + 9;
      if (len > footer_at - body)
        return "record" + at(p) + " (opcode " + std::to_string(op) + ") has length " +
               std::to_string(len) + " past the Footer";
      if (first && op != mcap_op::kHeader) return "the first record is not a Header";
      first = false;
      ++r.records[op];
      Cursor c{b, body, body + static_cast<std::size_t>(len)};
      std::string why = record(op, c, p);
      if (why.empty() && in_summary && op != mcap_op::kDataEnd && op != mcap_op::kSummaryOffset)
        why = group(op, p, body + len);
      if (!why.empty()) return why;
      p = body + static_cast<std::size_t>(len);
    }
    if (p != footer_at) return "records do not end at the Footer";
    if (data_end_at == 0) return "no Data End record";
    return "";
  }

  // one top-level record at byte p, its body in c
  std::string record(std::uint8_t op, Cursor& c, std::size_t p) {
    switch (op) {
      case mcap_op::kDataEnd:
        return data_end(c, p);
      case mcap_op::kSchema:
        return schema(c, p);
      case mcap_op::kChannel:
        return channel(c, p);
      case mcap_op::kMessage:
        if (in_summary) return "a Message in the summary section";
        return message(c, p, nullptr);
      case mcap_op::kChunk:
        if (in_summary) return "a Chunk in the summary section";
        return chunk(c, p);
      case mcap_op::kMessageIndex:
        return message_index(c, p);
      case mcap_op::kAttachment:
        return attachment(c, p);
      case mcap_op::kMetadata:
        metadata_at[p] = c.end - p;
        return "";
      case mcap_op::kStatistics:
        return statistics(c);
      case mcap_op::kChunkIndex:
        chunk_index_bodies.push_back(b.substr(c.p, c.end - c.p));
        return "";
      case mcap_op::kAttachmentIndex:
        attachment_index_bodies.push_back(b.substr(c.p, c.end - c.p));
        return "";
      case mcap_op::kMetadataIndex:
        metadata_index_bodies.push_back(b.substr(c.p, c.end - c.p));
        return "";
      case mcap_op::kSummaryOffset:
        return summary_offset(c, p);
      case mcap_op::kFooter:
        return "a Footer before the end";
      default:
        return "";
    }
  }

  // Data End: the data section's CRC; the summary section follows it
  std::string data_end(Cursor& c, std::size_t p) {
    if (in_summary) return "a second Data End";
    data_end_at = p;
    data_end_crc = static_cast<std::uint32_t>(c.u(4));
    in_summary = true;
    if (summary_start != 0 && summary_start != c.end)
      return "Footer summary_start does not follow Data End";
    return "";
  }

  // a Schema: new in the data section (or the same again), repeated unchanged in the summary
  std::string schema(Cursor& c, std::size_t p) {
    const auto id = static_cast<std::uint16_t>(c.u(2));
    const std::string name = c.str(), enc = c.str(), data = c.str();
    if (!c.ok || id == 0) return "bad Schema record" + at(p);
    if (r.schemas.count(id) && r.schemas[id] != data)
      return "Schema " + std::to_string(id) + " changes" + at(p);
    if (in_summary && !r.schemas.count(id))
      return "summary Schema " + std::to_string(id) + " is not in the data section";
    r.schemas[id] = data;
    r.schema_names[id] = name;
    if (enc == "protobuf" && !protos.count(id)) {
      ProtoSchema s;
      if (!load_proto(name, data, s))
        return "Schema " + name + " is not a FileDescriptorSet holding it" + at(p);
      protos[id] = std::move(s);
    }
    return "";
  }

  // a Channel on a known schema: new in the data section, repeated unchanged in the summary
  std::string channel(Cursor& c, std::size_t p) {
    const auto id = static_cast<std::uint16_t>(c.u(2));
    const auto schema = static_cast<std::uint16_t>(c.u(2));
    const std::string topic = c.str(), enc = c.str();
    c.str();
    if (!c.ok) return "bad Channel record" + at(p);
    if (schema != 0 && !r.schemas.count(schema))
      return "Channel " + topic + " refers to an unknown schema " + std::to_string(schema);
    if (r.topics.count(id) && r.topics[id] != topic)
      return "Channel " + std::to_string(id) + " changes" + at(p);
    if (in_summary && !r.topics.count(id))
      return "summary Channel " + std::to_string(id) + " is not in the data section";
    r.topics[id] = topic;
    r.encodings[id] = enc;
    r.channel_schema[id] = schema;
    return "";
  }

  // whether a message's bytes decode by its channel's encoding
  std::string decodes(std::uint16_t ch, const std::string& data, std::size_t p) {
    const std::string& enc = r.encodings[ch];
    if (enc == "json" && nlohmann::json::parse(data, nullptr, false).is_discarded())
      return "Message" + at(p) + " on " + r.topics[ch] + " is not JSON";
    if (enc == "protobuf") {
      const auto it = protos.find(r.channel_schema[ch]);
      if (it == protos.end()) return "protobuf channel " + r.topics[ch] + " without its schema";
      std::unique_ptr<pb::Message> m(it->second.prototype->New());
      if (!m->ParseFromString(data))
        return "Message" + at(p) + " on " + r.topics[ch] + " is not a " +
               it->second.prototype->GetDescriptor()->full_name();
    }
    return "";
  }

  // a Message on a known channel; in a chunk, `seen` collects it for the Message Indexes
  std::string message(Cursor& c, std::size_t p, ChunkSeen* seen) {
    const auto ch = static_cast<std::uint16_t>(c.u(2));
    c.u(4);
    const std::uint64_t t = c.u(8);
    c.u(8);
    if (!c.ok) return "short Message record" + at(p);
    if (!r.topics.count(ch)) return "a Message on unknown channel " + std::to_string(ch) + at(p);
    const std::string data = c.b.substr(c.p, c.end - c.p);
    const std::string why = decodes(ch, data, p);
    if (!why.empty()) return why;
    if (seen) seen->messages.emplace(ch, t, p);
    ++r.messages[ch];
    ++r.message_count;
    if (on_message && *on_message) (*on_message)(r.topics[ch], t, data);
    return "";
  }

  // a Chunk: decompressed, its size and CRC checked, its records walked
  std::string chunk(Cursor& c, std::size_t p) {
    ChunkSeen s;
    const std::uint64_t t0 = c.u(8), t1 = c.u(8);
    s.uncompressed = c.u(8);
    const auto crc = static_cast<std::uint32_t>(c.u(4));
    s.compression = c.str();
    const std::string stored = c.str(8);
    if (!c.ok || c.p != c.end) return "bad Chunk record" + at(p);
    s.start = p;
    s.length = c.end - p;
    s.compressed = stored.size();
    std::string plain, why;
    if (s.compression == "zstd") {
      if (!zstd_decompress(stored, s.uncompressed, plain, why)) return "Chunk" + at(p) + ": " + why;
      ++r.compressed_chunks;
    } else if (s.compression.empty()) {
      plain = stored;
      if (plain.size() != s.uncompressed) return "Chunk" + at(p) + ": wrong uncompressed_size";
    } else {
      return "Chunk" + at(p) + ": unknown compression " + s.compression;
    }
    if (crc != 0 && crc32(plain.data(), plain.size()) != crc) return "Chunk CRC mismatch" + at(p);
    std::size_t q = 0;
    while (q < plain.size()) {
      Cursor lc{plain, q, plain.size()};
      const auto op = static_cast<std::uint8_t>(lc.u(1));
      const std::uint64_t len = lc.u(8);
      if (!lc.ok || len > plain.size() - lc.p) return "record cut in the Chunk" + at(p);
      Cursor rc{plain, lc.p, lc.p + static_cast<std::size_t>(len)};
      if (op == mcap_op::kMessage) {
        why = message(rc, q, &s);
        if (!why.empty()) return why + " (in the Chunk" + at(p) + ")";
      } else if (op == mcap_op::kSchema || op == mcap_op::kChannel) {
        why = op == mcap_op::kSchema ? schema(rc, q) : channel(rc, q);
        if (!why.empty()) return why + " (in the Chunk" + at(p) + ")";
      } else {
        return "opcode " + std::to_string(op) + " inside the Chunk" + at(p);
      }
      q = rc.end;
    }
    for (const auto& [ch, t, off] : s.messages)
      if (t < t0 || t > t1) return "a message outside its Chunk's time range" + at(p);
    ++r.chunks;
    chunks.push_back(std::move(s));
    return "";
  }

  // a Message Index: after its chunk, each entry a message of its channel at that time
  std::string message_index(Cursor& c, std::size_t p) {
    if (chunks.empty()) return "a Message Index before any Chunk" + at(p);
    ChunkSeen& s = chunks.back();
    const auto ch = static_cast<std::uint16_t>(c.u(2));
    const std::uint64_t n = c.u(4);
    if (!c.ok || n % 16 != 0 || n != c.end - c.p) return "bad Message Index" + at(p);
    for (std::uint64_t i = 0; i < n / 16; ++i) {
      const std::uint64_t t = c.u(8), off = c.u(8);
      if (!s.messages.count({ch, t, off}))
        return "Message Index entry" + at(p) + " points at no message of its channel";
      ++s.indexed;
      ++r.indexed_messages;
    }
    if (s.index_at.count(ch)) return "two Message Indexes of one channel" + at(p);
    s.index_at[ch] = p;
    s.index_bytes += c.end - p;
    return "";
  }

  // an Attachment: its CRC of the fields before it
  std::string attachment(Cursor& c, std::size_t p) {
    const std::size_t from = c.p;
    c.u(8);
    c.u(8);
    const std::string name = c.str();
    c.str();
    const std::string data = c.str(8);
    const std::size_t crc_at = c.p;
    const auto crc = static_cast<std::uint32_t>(c.u(4));
    if (!c.ok || c.p != c.end) return "bad Attachment" + at(p);
    if (crc != 0 && crc32(b.data() + from, crc_at - from) != crc)
      return "Attachment CRC mismatch" + at(p);
    r.attachments[name] = data;
    attachments_at[p] = c.end - p;
    return "";
  }

  // Statistics: the counts, checked against what the walk found at the end
  std::string statistics(Cursor& c) {
    stats.have = true;
    stats.messages = c.u(8);
    stats.schemas = c.u(2);
    stats.channels = c.u(4);
    stats.attachments = c.u(4);
    stats.metadata = c.u(4);
    stats.chunks = c.u(4);
    c.u(8);
    c.u(8);
    const std::uint64_t mlen = c.u(4);
    const std::size_t mend = c.p + mlen;
    if (!c.ok || mend > c.end) return "bad Statistics record";
    while (c.p < mend) {
      const auto id = static_cast<std::uint16_t>(c.u(2));
      stats.counts[id] = c.u(8);
    }
    if (!c.ok || c.p != mend) return "bad Statistics channel_message_counts";
    return "";
  }

  // a Summary Offset, after Footer summary_offset_start; matched to its group at the end
  std::string summary_offset(Cursor& c, std::size_t p) {
    const auto gop = static_cast<std::uint8_t>(c.u(1));
    const std::uint64_t gs = c.u(8), gl = c.u(8);
    if (!c.ok) return "bad Summary Offset record";
    if (summary_offset_start == 0 || p < summary_offset_start)
      return "a Summary Offset before Footer summary_offset_start";
    offsets.emplace_back(gop, gs, gl);
    return "";
  }

  // a summary record from byte p to `end`: records of one opcode stand together
  std::string group(std::uint8_t op, std::size_t p, std::uint64_t end) {
    if (op != last_summary_op && summary_groups.count(op))
      return "summary records of opcode " + std::to_string(op) + " are not grouped";
    auto& g = summary_groups[op];
    if (op != last_summary_op) g.first = p;
    g.second = end - g.first;
    last_summary_op = op;
    return "";
  }

  // each Chunk Index names a chunk of the data section as found, with its Message Indexes
  std::string chunk_indexes() {
    if (chunk_index_bodies.size() != chunks.size())
      return std::to_string(chunk_index_bodies.size()) + " Chunk Indexes for " +
             std::to_string(chunks.size()) + " Chunks";
    for (std::size_t i = 0; i < chunks.size(); ++i) {
      const ChunkSeen& s = chunks[i];
      Cursor c{chunk_index_bodies[i], 0, chunk_index_bodies[i].size()};
      c.u(8);
      c.u(8);
      const std::uint64_t start = c.u(8), length = c.u(8);
      const std::uint64_t mlen = c.u(4);
      std::map<std::uint16_t, std::uint64_t> idx;
      const std::size_t mend = c.p + mlen;
      while (c.ok && c.p < mend) {
        const auto ch = static_cast<std::uint16_t>(c.u(2));
        idx[ch] = c.u(8);
      }
      const std::uint64_t index_len = c.u(8);
      const std::string comp = c.str();
      const std::uint64_t csize = c.u(8), usize = c.u(8);
      const std::string n = "Chunk Index " + std::to_string(i);
      if (!c.ok || c.p != c.end) return "bad " + n;
      if (start != s.start || length != s.length) return n + " does not point at its Chunk";
      if (idx != s.index_at || index_len != s.index_bytes)
        return n + " does not point at the chunk's Message Indexes";
      if (comp != s.compression || csize != s.compressed || usize != s.uncompressed)
        return n + " has the wrong compression or sizes";
      if (s.indexed != s.messages.size()) return n + ": not every message is indexed";
    }
    return "";
  }

  // each Attachment and Metadata Index points at its record
  std::string other_indexes() {
    for (const auto& body : attachment_index_bodies) {
      Cursor c{body, 0, body.size()};
      const std::uint64_t off = c.u(8), len = c.u(8);
      if (!c.ok || !attachments_at.count(off) || attachments_at[off] != len)
        return "an Attachment Index points at no Attachment";
    }
    for (const auto& body : metadata_index_bodies) {
      Cursor c{body, 0, body.size()};
      const std::uint64_t off = c.u(8), len = c.u(8);
      if (!c.ok || !metadata_at.count(off) || metadata_at[off] != len)
        return "a Metadata Index points at no Metadata record";
    }
    if (attachment_index_bodies.size() != attachments_at.size())
      return "not every Attachment has an Attachment Index";
    if (metadata_index_bodies.size() != metadata_at.size())
      return "not every Metadata record has a Metadata Index";
    return "";
  }

  // Data End's CRC and the Footer's summary CRC, where the writer gave them
  std::string crcs() {
    if (data_end_crc != 0) {
      if (crc32(b.data(), data_end_at) != data_end_crc) return "Data End CRC mismatch";
      r.data_crc_checked = true;
    }
    if (summary_start != 0 && summary_crc != 0) {
      if (crc32(b.data() + summary_start, footer_at + 1 + 8 + 16 - summary_start) != summary_crc)
        return "Footer summary CRC mismatch";
      r.summary_crc_checked = true;
    }
    return "";
  }

  // every Summary Offset points at its group, and the Statistics count what is there
  std::string summary() {
    for (const auto& [op, gs, gl] : offsets) {
      const auto it = summary_groups.find(op);
      if (it == summary_groups.end() || it->second.first != gs || it->second.second != gl)
        return "Summary Offset of opcode " + std::to_string(op) + " does not match its group";
    }
    if (offsets.size() != summary_groups.size())
      return "not every summary group has a Summary Offset";
    if (stats.have) {
      if (stats.messages != r.message_count) return "Statistics message_count is wrong";
      if (stats.schemas != r.schemas.size()) return "Statistics schema_count is wrong";
      if (stats.channels != r.topics.size()) return "Statistics channel_count is wrong";
      if (stats.chunks != chunks.size()) return "Statistics chunk_count is wrong";
      if (stats.attachments != attachments_at.size()) return "Statistics attachment_count is wrong";
      if (stats.metadata != metadata_at.size()) return "Statistics metadata_count is wrong";
      if (stats.counts != r.messages) return "Statistics channel_message_counts are wrong";
    }
    return "";
  }
};

}  // namespace

McapCheck check_mcap(const std::string& path, const McapMessageFn& on_message) {
  Checker c;
  c.on_message = &on_message;
  std::string why = c.load(path);
  if (why.empty()) why = c.footer();
  if (why.empty()) why = c.walk();
  if (why.empty()) why = c.crcs();
  if (why.empty()) why = c.summary();
  if (why.empty()) why = c.chunk_indexes();
  if (why.empty()) why = c.other_indexes();
  c.r.ok = why.empty();
  c.r.error = why;
  return c.r;
}

}  // namespace bipedlab::rec
