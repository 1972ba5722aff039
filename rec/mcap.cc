#include "rec/mcap.h"

#include <cstring>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <tuple>

#include "rec/session_log.h"

namespace bipedlab::rec {

namespace {

void put(std::string& s, std::uint64_t v, int bytes) {
  for (int i = 0; i < bytes; ++i) s.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}
void put_str(std::string& s, const std::string& v) {
  put(s, v.size(), 4);
  s += v;
}
std::string op_len(std::uint8_t op, std::uint64_t len) {
  std::string s(1, static_cast<char>(op));
  put(s, len, 8);
  return s;
}

}  // namespace

McapWriter::McapWriter(const std::string& path, const std::string& profile,
                       const std::string& library)
    : path_(path), out_(path, std::ios::binary | std::ios::trunc) {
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
  record(mcap_op::kSchema, schema_body(s));
  schemas_.push_back(s);
  return s.id;
}

std::uint16_t McapWriter::add_channel(std::uint16_t schema_id, const std::string& topic,
                                      const std::string& message_encoding,
                                      const std::map<std::string, std::string>& metadata) {
  Channel c{static_cast<std::uint16_t>(channels_.size()), schema_id, topic, message_encoding,
            metadata};
  record(mcap_op::kChannel, channel_body(c));
  channels_.push_back(c);
  sequence_.push_back(0);
  return c.id;
}

void McapWriter::message(std::uint16_t channel, std::uint64_t log_time, std::uint64_t publish_time,
                         const std::string& data) {
  if (channel >= channels_.size()) throw std::logic_error("mcap: unknown channel");
  std::string b;
  put(b, channel, 2);
  put(b, sequence_[channel]++, 4);
  put(b, log_time, 8);
  put(b, publish_time, 8);
  b += data;
  record(mcap_op::kMessage, b);
  ++channel_counts_[channel];
  if (message_count_ == 0 || log_time < start_time_) start_time_ = log_time;
  if (message_count_ == 0 || log_time > end_time_) end_time_ = log_time;
  ++message_count_;
}

void McapWriter::close() {
  if (closed_) return;
  closed_ = true;
  // Data End: the CRC of every byte before it (from the leading magic on)
  std::string de;
  put(de, crc_, 4);
  record(mcap_op::kDataEnd, de);
  // the summary section, grouped by opcode; its CRC runs from here through the Footer's
  // summary_offset_start field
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
  put(st, 0, 4);  // attachments
  put(st, 0, 4);  // metadata
  put(st, 0, 4);  // chunks
  put(st, start_time_, 8);
  put(st, end_time_, 8);
  std::string counts;
  for (const auto& [id, n] : channel_counts_) {
    put(counts, id, 2);
    put(counts, n, 8);
  }
  put_str(st, counts);  // Map<uint16, uint64>
  group(mcap_op::kStatistics, {st});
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
  raw(std::string(kMcapMagic, 8));
  out_.flush();
  const bool good = out_.good();
  out_.close();
  if (!good || out_.fail()) throw std::runtime_error("cannot write " + path_);
}

// --- the checker ---

namespace {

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
  std::string str() {
    const std::uint64_t n = u(4);
    if (!ok || p + n > end) {
      ok = false;
      return {};
    }
    std::string s = b.substr(p, n);
    p += n;
    return s;
  }
};

// the Statistics record, as read
struct Stats {
  bool have = false;
  std::uint64_t messages = 0, schemas = 0, channels = 0;
  std::map<std::uint16_t, std::uint64_t> counts;
};

// one check of one file: its bytes, what was found so far and the walk's state. Every step
// returns "" or the first structural problem
struct Checker {
  std::string b;  // the whole file
  McapCheck r;
  // from the Footer
  std::size_t footer_at = 0;
  std::uint64_t summary_start = 0, summary_offset_start = 0;
  std::uint32_t summary_crc = 0;
  // the walk
  bool in_summary = false;
  std::uint64_t data_end_at = 0;
  std::uint32_t data_end_crc = 0;
  Stats stats;
  std::vector<std::tuple<std::uint8_t, std::uint64_t, std::uint64_t>> offsets;
  std::map<std::uint8_t, std::pair<std::uint64_t, std::uint64_t>>
      summary_groups;  // op → start, len
  std::uint8_t last_summary_op = 0;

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
      if (p + 9 > footer_at) return "record header cut at byte " + std::to_string(p);
      const auto op = static_cast<std::uint8_t>(b[p]);
      Cursor lc{b, p + 1, footer_at};
      const std::uint64_t len = lc.u(8);
      const std::size_t body = p + 9;
      if (len > footer_at - body)
        return "record at byte " + std::to_string(p) + " (opcode " + std::to_string(op) +
               ") has length " + std::to_string(len) + " past the Footer";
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

  // one record at byte p, its body in c
  std::string record(std::uint8_t op, Cursor& c, std::size_t p) {
    switch (op) {
      case mcap_op::kDataEnd:
        return data_end(c, p);
      case mcap_op::kSchema:
        return schema(c, p);
      case mcap_op::kChannel:
        return channel(c, p);
      case mcap_op::kMessage:
        return message(c, p);
      case mcap_op::kStatistics:
        return statistics(c);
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

  // a Schema: new in the data section, repeated unchanged in the summary
  std::string schema(Cursor& c, std::size_t p) {
    const auto id = static_cast<std::uint16_t>(c.u(2));
    c.str();
    const std::string enc = c.str(), data = c.str();
    if (!c.ok || id == 0) return "bad Schema record at byte " + std::to_string(p);
    if (!in_summary) {
      r.schemas[id] = data;
    } else if (!r.schemas.count(id) || r.schemas[id] != data) {
      return "summary Schema " + std::to_string(id) + " differs from the data section's";
    }
    return "";
  }

  // a Channel on a known schema: new in the data section, repeated unchanged in the summary
  std::string channel(Cursor& c, std::size_t p) {
    const auto id = static_cast<std::uint16_t>(c.u(2));
    const auto schema = static_cast<std::uint16_t>(c.u(2));
    const std::string topic = c.str();
    c.str();
    const std::string map = c.str();
    if (!c.ok) return "bad Channel record at byte " + std::to_string(p);
    if (schema != 0 && !r.schemas.count(schema))
      return "Channel " + topic + " refers to an unknown schema " + std::to_string(schema);
    if (!in_summary) {
      r.topics[id] = topic;
      r.channel_schema[id] = schema;
    } else if (!r.topics.count(id) || r.topics[id] != topic) {
      return "summary Channel " + std::to_string(id) + " differs from the data section's";
    }
    return "";
  }

  // a Message: in the data section, on a known channel, a JSON document
  std::string message(Cursor& c, std::size_t p) {
    if (in_summary) return "a Message in the summary section";
    const auto ch = static_cast<std::uint16_t>(c.u(2));
    c.u(4);
    c.u(8);
    c.u(8);
    if (!c.ok) return "short Message record at byte " + std::to_string(p);
    if (!r.topics.count(ch))
      return "a Message on unknown channel " + std::to_string(ch) + " at byte " + std::to_string(p);
    const std::string data = b.substr(c.p, c.end - c.p);
    if (nlohmann::json::parse(data, nullptr, false).is_discarded())
      return "Message at byte " + std::to_string(p) + " on " + r.topics[ch] + " is not JSON";
    ++r.messages[ch];
    ++r.message_count;
    return "";
  }

  // Statistics: the counts, checked against what the walk found at the end
  std::string statistics(Cursor& c) {
    stats.have = true;
    stats.messages = c.u(8);
    stats.schemas = c.u(2);
    stats.channels = c.u(4);
    c.u(4);
    c.u(4);
    c.u(4);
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
      if (stats.counts != r.messages) return "Statistics channel_message_counts are wrong";
    }
    return "";
  }
};

}  // namespace

McapCheck check_mcap(const std::string& path) {
  Checker c;
  std::string why = c.load(path);
  if (why.empty()) why = c.footer();
  if (why.empty()) why = c.walk();
  if (why.empty()) why = c.crcs();
  if (why.empty()) why = c.summary();
  c.r.ok = why.empty();
  c.r.error = why;
  return c.r;
}

}  // namespace bipedlab::rec
