// config: one reader and one error style for every JSON file of the project.
#pragma once

#include <initializer_list>
#include <memory>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

namespace bipedlab {

// a config file is missing, malformed or has a wrong field; what() is one line naming the
// file, the field and what was expected
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// a number as the error messages write it (shortest of the stream's default format: 3600, 1e+06)
std::string format_number(double v);

// a node of a parsed JSON file that knows its file and path, so every error names both
class ConfigNode {
 public:
  // parse a file; throws ConfigError naming the file on a missing file or bad JSON
  static ConfigNode load_file(const std::string& path);
  // parse text (tests, network payloads); `origin` names it in errors
  static ConfigNode parse(const std::string& text, const std::string& origin);

  // required member of an object
  ConfigNode at(const std::string& key) const;
  // element of an array
  ConfigNode at(std::size_t i) const;
  bool has(const std::string& key) const;
  // number of elements of an array (fails if not an array)
  std::size_t size() const;

  // typed reads of this node, with range checks
  double as_number(double lo, double hi) const;
  long long as_integer(long long lo, long long hi) const;
  std::string as_string() const;
  bool as_bool() const;
  std::vector<double> as_numbers(std::size_t n, double lo, double hi) const;

  // typed reads of required members
  double number(const std::string& key, double lo, double hi) const;
  long long integer(const std::string& key, long long lo, long long hi) const;
  std::string string(const std::string& key) const;
  bool boolean(const std::string& key) const;
  std::string choice(const std::string& key, std::initializer_list<const char*> options) const;
  std::string choice(const std::string& key, const std::vector<std::string>& options) const;

  // optional members with a default
  double number_or(const std::string& key, double lo, double hi, double fallback) const;
  long long integer_or(const std::string& key, long long lo, long long hi,
                       long long fallback) const;
  bool boolean_or(const std::string& key, bool fallback) const;

  // this node must be an object with only these keys (catches typos)
  void expect_keys(std::initializer_list<const char*> keys) const;
  void expect_keys(const std::vector<std::string>& keys) const;
  // this node must be an object / an array
  void expect_object() const;
  void expect_array() const;

  // throw ConfigError "file: path: what"
  [[noreturn]] void fail(const std::string& what) const;

  const std::string& file() const { return file_; }
  const std::string& path() const { return path_; }
  const nlohmann::json& json() const { return *node_; }

 private:
  ConfigNode(std::shared_ptr<const nlohmann::json> root, const nlohmann::json* node,
             std::string file, std::string path);
  std::string child_path(const std::string& key) const;
  std::string type_name() const;

  std::shared_ptr<const nlohmann::json> root_;
  const nlohmann::json* node_;
  std::string file_;
  std::string path_;
};

// 64-bit FNV-1a of bytes, as 16 hex digits (content hashes of description files)
std::string fnv1a_hex(const std::string& bytes);

}  // namespace bipedlab
