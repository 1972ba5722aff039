#include "core/config.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace bipedlab {

std::string format_number(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

ConfigNode::ConfigNode(std::shared_ptr<const nlohmann::json> root, const nlohmann::json* node,
                       std::string file, std::string path)
    : root_(std::move(root)), node_(node), file_(std::move(file)), path_(std::move(path)) {}

ConfigNode ConfigNode::load_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(path + ": cannot open file");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw ConfigError(path + ": read error");
  return parse(text.str(), path);
}

ConfigNode ConfigNode::parse(const std::string& text, const std::string& origin) {
  auto root = std::make_shared<nlohmann::json>();
  try {
    *root = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    // nlohmann's message names the byte; keep only its own description
    std::string what = e.what();
    auto pos = what.find("parse error");
    throw ConfigError(origin +
                      ": invalid JSON: " + (pos == std::string::npos ? what : what.substr(pos)));
  }
  const nlohmann::json* node = root.get();
  return ConfigNode(std::move(root), node, origin, "");
}

std::string ConfigNode::child_path(const std::string& key) const {
  return path_.empty() ? key : path_ + "." + key;
}

std::string ConfigNode::type_name() const { return node_->type_name(); }

void ConfigNode::fail(const std::string& what) const {
  throw ConfigError(file_ + ": " + (path_.empty() ? std::string("top level") : path_) + ": " +
                    what);
}

void ConfigNode::expect_object() const {
  if (!node_->is_object()) fail(std::string("expected an object, got ") + type_name());
}

void ConfigNode::expect_array() const {
  if (!node_->is_array()) fail(std::string("expected an array, got ") + type_name());
}

bool ConfigNode::has(const std::string& key) const {
  return node_->is_object() && node_->contains(key);
}

ConfigNode ConfigNode::at(const std::string& key) const {
  expect_object();
  auto it = node_->find(key);
  if (it == node_->end()) {
    ConfigNode missing(root_, node_, file_, child_path(key));
    missing.fail("missing field");
  }
  return ConfigNode(root_, &*it, file_, child_path(key));
}

ConfigNode ConfigNode::at(std::size_t i) const {
  expect_array();
  if (i >= node_->size()) fail("index " + std::to_string(i) + " out of range");
  return ConfigNode(root_, &(*node_)[i], file_, path_ + "[" + std::to_string(i) + "]");
}

std::size_t ConfigNode::size() const {
  expect_array();
  return node_->size();
}

double ConfigNode::as_number(double lo, double hi) const {
  if (!node_->is_number()) fail(std::string("expected a number, got ") + type_name());
  double v = node_->get<double>();
  if (!std::isfinite(v) || v < lo || v > hi)
    fail("expected a number in [" + format_number(lo) + ", " + format_number(hi) + "], got " +
         format_number(v));
  return v;
}

long long ConfigNode::as_integer(long long lo, long long hi) const {
  if (!node_->is_number_integer())
    fail(std::string("expected an integer, got ") +
         (node_->is_number() ? "a fractional number" : type_name()));
  long long v = node_->get<long long>();
  if (v < lo || v > hi)
    fail("expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " +
         std::to_string(v));
  return v;
}

std::string ConfigNode::as_string() const {
  if (!node_->is_string()) fail(std::string("expected a string, got ") + type_name());
  return node_->get<std::string>();
}

bool ConfigNode::as_bool() const {
  if (!node_->is_boolean()) fail(std::string("expected true or false, got ") + type_name());
  return node_->get<bool>();
}

std::vector<double> ConfigNode::as_numbers(std::size_t n, double lo, double hi) const {
  if (!node_->is_array() || node_->size() != n)
    fail("expected an array of " + std::to_string(n) + " numbers, got " +
         (node_->is_array() ? "an array of " + std::to_string(node_->size()) : type_name()));
  std::vector<double> out;
  out.reserve(n);
  for (std::size_t i = 0; i < n; ++i) out.push_back(at(i).as_number(lo, hi));
  return out;
}

double ConfigNode::number(const std::string& key, double lo, double hi) const {
  return at(key).as_number(lo, hi);
}

long long ConfigNode::integer(const std::string& key, long long lo, long long hi) const {
  return at(key).as_integer(lo, hi);
}

std::string ConfigNode::string(const std::string& key) const { return at(key).as_string(); }

bool ConfigNode::boolean(const std::string& key) const { return at(key).as_bool(); }

std::string ConfigNode::choice(const std::string& key,
                               std::initializer_list<const char*> options) const {
  return choice(key, std::vector<std::string>(options.begin(), options.end()));
}

std::string ConfigNode::choice(const std::string& key,
                               const std::vector<std::string>& options) const {
  ConfigNode n = at(key);
  std::string v = n.as_string();
  std::string list;
  for (const std::string& o : options) {
    if (v == o) return v;
    list += (list.empty() ? "" : ", ") + std::string("'") + o + "'";
  }
  n.fail("expected one of " + list + ", got '" + v + "'");
}

double ConfigNode::number_or(const std::string& key, double lo, double hi, double fallback) const {
  return has(key) ? number(key, lo, hi) : fallback;
}

long long ConfigNode::integer_or(const std::string& key, long long lo, long long hi,
                                 long long fallback) const {
  return has(key) ? integer(key, lo, hi) : fallback;
}

bool ConfigNode::boolean_or(const std::string& key, bool fallback) const {
  return has(key) ? boolean(key) : fallback;
}

void ConfigNode::expect_keys(std::initializer_list<const char*> keys) const {
  expect_keys(std::vector<std::string>(keys.begin(), keys.end()));
}

void ConfigNode::expect_keys(const std::vector<std::string>& keys) const {
  expect_object();
  for (auto it = node_->begin(); it != node_->end(); ++it) {
    bool known = false;
    for (const std::string& k : keys) known = known || it.key() == k;
    if (!known) {
      std::string list;
      for (const std::string& k : keys) list += (list.empty() ? "" : ", ") + k;
      ConfigNode(root_, &it.value(), file_, child_path(it.key()))
          .fail("unknown field (known: " + list + ")");
    }
  }
}

std::string fnv1a_hex(const std::string& bytes) {
  unsigned long long h = 14695981039346656037ULL;
  for (char ch : bytes) {
    const auto c = static_cast<unsigned char>(ch);
    h ^= c;
    h *= 1099511628211ULL;
  }
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", h);
  return buf;
}

}  // namespace bipedlab
