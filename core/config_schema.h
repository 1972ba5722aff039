// config_schema: a config section as a table — per key its member, type, range, default and a
// one-line doc — from which one place derives the parsing (unknown keys and out-of-range values
// refused with ConfigError naming the file and the key path), to_json, and the key table of the
// docs. Members are reached by a generic accessor: [](auto& c) -> auto& { return c.x.y; }
#pragma once

#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "core/config.h"

namespace bipedlab {

// one documented key (the docs' table)
struct ConfigKeyDoc {
  std::string key;       // its path, e.g. "learn.reward.a0"
  std::string type;      // "number", "integer", "true/false", "string", "one of ...", "object" ...
  std::string range;     // e.g. "[0, 3600]", "(0, 1)"; empty where none
  std::string fallback;  // the default as JSON; empty for a sub-section
  std::string doc;
};

// the docs' table of keys as Markdown (| key | type | range | default | meaning |)
std::string config_keys_markdown(const std::vector<ConfigKeyDoc>& keys);

template <class C>
class ConfigSection {
 public:
  // a number in [lo, hi]
  template <class Get>
  ConfigSection& number(const char* key, Get get, double lo, double hi, const char* doc) {
    Row r = row(key, "number", doc, "[" + format_number(lo) + ", " + format_number(hi) + "]");
    r.read = [get, key, lo, hi](const ConfigNode& n, C& c) { get(c) = n.number(key, lo, hi); };
    r.write = [get, key](const C& c, nlohmann::json& j) { j[key] = get(c); };
    r.fallback = [get](const C& c) { return nlohmann::json(get(c)).dump(); };
    return add(std::move(r));
  }
  // an integer in [lo, hi], into a member of any integer type
  template <class Get>
  ConfigSection& integer(const char* key, Get get, long long lo, long long hi, const char* doc) {
    Row r = row(key, "integer", doc, "[" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
    r.read = [get, key, lo, hi](const ConfigNode& n, C& c) {
      using T = std::decay_t<decltype(get(c))>;
      get(c) = static_cast<T>(n.integer(key, lo, hi));
    };
    r.write = [get, key](const C& c, nlohmann::json& j) { j[key] = get(c); };
    r.fallback = [get](const C& c) { return nlohmann::json(get(c)).dump(); };
    return add(std::move(r));
  }
  template <class Get>
  ConfigSection& boolean(const char* key, Get get, const char* doc) {
    Row r = row(key, "true/false", doc, "");
    r.read = [get, key](const ConfigNode& n, C& c) { get(c) = n.boolean(key); };
    r.write = [get, key](const C& c, nlohmann::json& j) { j[key] = get(c); };
    r.fallback = [get](const C& c) { return nlohmann::json(get(c)).dump(); };
    return add(std::move(r));
  }
  // a string, any (a file name, free text)
  template <class Get>
  ConfigSection& text(const char* key, Get get, const char* doc) {
    Row r = row(key, "string", doc, "");
    r.read = [get, key](const ConfigNode& n, C& c) { get(c) = n.string(key); };
    r.write = [get, key](const C& c, nlohmann::json& j) { j[key] = get(c); };
    r.fallback = [get](const C& c) { return nlohmann::json(get(c)).dump(); };
    return add(std::move(r));
  }
  // one of the given strings
  template <class Get>
  ConfigSection& choice(const char* key, Get get, std::vector<std::string> options,
                        const char* doc) {
    std::string list;
    for (const std::string& o : options) list += (list.empty() ? "" : ", ") + ("'" + o + "'");
    Row r = row(key, "one of " + list, doc, "");
    r.read = [get, key, options](const ConfigNode& n, C& c) { get(c) = n.choice(key, options); };
    r.write = [get, key](const C& c, nlohmann::json& j) { j[key] = get(c); };
    r.fallback = [get](const C& c) { return nlohmann::json(get(c)).dump(); };
    return add(std::move(r));
  }
  // the last key also refuses the values `refused` says yes to, with `message` (an open bound:
  // "expected γ in (0, 1)"); `range`: the docs' range instead of the closed one
  template <class Pred>
  ConfigSection& refuse(Pred refused, std::string message, std::string range) {
    Row& r = rows_.back();
    auto read = r.read;
    const std::string key = r.key;
    r.read = [read, refused, message, key](const ConfigNode& n, C& c) {
      read(n, c);
      if (refused(c)) n.at(key).fail(message);
    };
    r.range = std::move(range);
    return *this;
  }
  // a key this table neither reads nor writes (a sub-section, a list, free text): known to
  // expect_keys, listed in the docs
  ConfigSection& other(const char* key, const char* type, const char* doc) {
    Row r = row(key, type, doc, "");
    return add(std::move(r));
  }

  // the rows of another section whose struct get(c) reaches: its keys become this one's
  template <class D, class Get>
  ConfigSection& merge(const ConfigSection<D>& sub, Get get) {
    for (const auto& s : sub.rows_) {
      Row r = row(s.key.c_str(), s.type, s.doc.c_str(), s.range);
      if (s.read) r.read = [f = s.read, get](const ConfigNode& n, C& c) { f(n, get(c)); };
      if (s.write) r.write = [f = s.write, get](const C& c, nlohmann::json& j) { f(get(c), j); };
      if (s.fallback) r.fallback = [f = s.fallback, get](const C& c) { return f(get(c)); };
      add(std::move(r));
    }
    return *this;
  }

  // n must hold only this table's keys; each key present is read into c, in the table's order
  void read(const ConfigNode& n, C& c) const {
    std::vector<std::string> keys;
    for (const Row& r : rows_) keys.push_back(r.key);
    n.expect_keys(keys);
    for (const Row& r : rows_)
      if (r.read && n.has(r.key)) r.read(n, c);
  }
  // every key the table reads, with c's values
  void write(const C& c, nlohmann::json& j) const {
    for (const Row& r : rows_)
      if (r.write) r.write(c, j);
  }
  // the keys with their defaults (those of `defaults`), each under prefix ("learn.reward.")
  void document(const C& defaults, const std::string& prefix,
                std::vector<ConfigKeyDoc>& out) const {
    for (const Row& r : rows_)
      out.push_back(
          {prefix + r.key, r.type, r.range, r.fallback ? r.fallback(defaults) : "", r.doc});
  }

 private:
  template <class D>
  friend class ConfigSection;
  struct Row {
    std::string key, type, doc, range;
    std::function<void(const ConfigNode&, C&)> read;
    std::function<void(const C&, nlohmann::json&)> write;
    std::function<std::string(const C&)> fallback;
  };
  static Row row(const char* key, std::string type, const char* doc, std::string range) {
    Row r;
    r.key = key;
    r.type = std::move(type);
    r.doc = doc;
    r.range = std::move(range);
    return r;
  }
  ConfigSection& add(Row r) {
    rows_.push_back(std::move(r));
    return *this;
  }
  std::vector<Row> rows_;
};

}  // namespace bipedlab
