// support: files and directories for the experiment-database tests
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <fstream>
#include <iterator>
#include <string>

namespace bipedlab::db::test {

// a fresh directory under /tmp named prefix-XXXXXX
inline std::string temp_dir(const std::string& prefix) {
  std::string tmpl = "/tmp/" + prefix + "-XXXXXX";
  const char* d = ::mkdtemp(tmpl.data());
  EXPECT_NE(d, nullptr) << tmpl;
  return d ? d : "/tmp";
}

inline std::string read_file(const std::string& p) {
  std::ifstream f(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

inline void write_file(const std::string& p, const std::string& s) {
  std::ofstream f(p, std::ios::binary | std::ios::trunc);
  f << s;
}

}  // namespace bipedlab::db::test
