// the shared key file and HMAC-SHA256
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "net/auth.h"

using namespace bipedlab::net;

namespace {
// a new empty directory of its own, removed when the test ends (a name made of the pid alone
// was reused by a later process on a long-lived machine: the key was "already there")
struct FreshDir {
  std::string path;
  explicit FreshDir(const std::string& stem) {
    std::string t = testing::TempDir() + stem + "XXXXXX";
    if (::mkdtemp(t.data()) == nullptr) throw std::runtime_error("mkdtemp " + t);
    path = t;
  }
  ~FreshDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
};

std::string hex(const std::string& b) {
  static const char* d = "0123456789abcdef";
  std::string o;
  for (unsigned char c : b) o += std::string{d[c >> 4], d[c & 15]};
  return o;
}
}  // namespace

TEST(Auth, HmacSha256Rfc4231TestCase1) {
  EXPECT_EQ(hex(hmac_sha256(std::string(20, '\x0b'), "Hi There")),
            "b0344c61d8db38535ca8afceaf0bf12b881dc200c9833da726e9376c2e32cff7");
}

TEST(Auth, ResponseDependsOnKeyNonceAndSession) {
  const std::string k = std::string(32, 'k'), n = std::string(32, 'n');
  EXPECT_EQ(auth_hmac(k, n, 1), auth_hmac(k, n, 1));
  EXPECT_NE(auth_hmac(k, n, 1), auth_hmac(k, n, 2));
  EXPECT_NE(auth_hmac(k, n, 1), auth_hmac(std::string(32, 'j'), n, 1));
  EXPECT_NE(auth_hmac(k, n, 1), auth_hmac(k, std::string(32, 'm'), 1));
  EXPECT_TRUE(equal_ct("abc", "abc"));
  EXPECT_FALSE(equal_ct("abc", "abd"));
  EXPECT_FALSE(equal_ct("abc", "ab"));
  EXPECT_NE(random_bytes(32), random_bytes(32));
}

TEST(Auth, KeyFileIsCreatedPrivateAndReloads) {
  const FreshDir fresh("keytest_");
  const std::string dir = fresh.path;
  std::string path = dir + "/sub/key";
  bool created = false;
  std::string k1 = load_or_create_key(path, &created);
  EXPECT_TRUE(created);
  EXPECT_EQ(k1.size(), 32u);
  struct stat st {};
  ASSERT_EQ(stat(path.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  std::string k2 = load_or_create_key(path, &created);
  EXPECT_FALSE(created);
  EXPECT_EQ(k1, k2);
  EXPECT_EQ(load_key(path), k1);
}

TEST(Auth, ProgramsStartingTogetherAgreeOnOneNewKey) {
  // a sweep's ranks, or a resident and an app started at once, may all create the key file:
  // exactly one creates it, every one gets the same key, no temporary file is left
  const FreshDir fresh("keyrace_");
  const std::string dir = fresh.path;
  for (int round = 0; round < 20; ++round) {
    const std::string path = dir + "/r" + std::to_string(round) + "/key";
    constexpr int kThreads = 8;
    std::vector<std::string> keys(kThreads), errors(kThreads);
    std::atomic<int> created_count{0};
    std::atomic<bool> go{false};
    std::vector<std::thread> threads;
    for (int i = 0; i < kThreads; ++i)
      threads.emplace_back([&, i] {
        while (!go.load()) std::this_thread::yield();
        try {
          bool created = false;
          keys[std::size_t(i)] = load_or_create_key(path, &created);
          if (created) ++created_count;
        } catch (const std::exception& e) {
          errors[std::size_t(i)] = e.what();
        }
      });
    go = true;
    for (auto& t : threads) t.join();
    for (int i = 0; i < kThreads; ++i) {
      EXPECT_EQ(errors[std::size_t(i)], "") << "round " << round;
      EXPECT_EQ(keys[std::size_t(i)], keys[0]) << "round " << round;
    }
    EXPECT_EQ(created_count.load(), 1) << "round " << round;
    EXPECT_EQ(load_key(path), keys[0]);
    std::ifstream dirlist(dir + "/r" + std::to_string(round) + "/key.new");
    EXPECT_FALSE(dirlist.good());
  }
}

TEST(Auth, BadKeyFilesAreRefusedNamingTheProblem) {
  const FreshDir fresh("badkey_");
  const std::string path = fresh.path + "/key";
  auto msg = [&](const std::string& content, mode_t mode) {
    std::ofstream(path) << content;
    chmod(path.c_str(), mode);
    try {
      load_key(path);
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(msg(std::string(64, 'a'), 0644).find("readable by group or others"), std::string::npos);
  EXPECT_NE(msg("abc", 0600).find("expected at least 32 hex digits"), std::string::npos);
  EXPECT_NE(msg(std::string(62, 'a') + "zz", 0600).find("not a hex digit"), std::string::npos);
  EXPECT_EQ(msg(std::string(64, 'a'), 0600), "");
  EXPECT_THROW(load_key("/nonexistent/key"), std::runtime_error);
}
