#include "learn/experience_replay.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>

namespace bipedlab {

ReplayBuffer::ReplayBuffer(int capacity, int state_dim, int action_dim)
    : capacity_(capacity), state_dim_(state_dim), action_dim_(action_dim) {
  if (capacity < 1 || state_dim < 1 || action_dim < 1)
    throw std::invalid_argument("replay: capacity and dimensions must be ≥ 1");
  X_.resize(state_dim, capacity);
  Xn_.resize(state_dim, capacity);
  U_.resize(action_dim, capacity);
  logp_.resize(capacity);
  r_.resize(capacity);
  flags_.assign(std::size_t(capacity), 0);
}

void ReplayBuffer::add(const Transition& t) {
  if (t.x.size() != state_dim_ || t.x_next.size() != state_dim_ || t.u.size() != action_dim_)
    throw std::invalid_argument("replay: sample of sizes x " + std::to_string(t.x.size()) + ", u " +
                                std::to_string(t.u.size()) + ", x_next " +
                                std::to_string(t.x_next.size()) + "; expected " +
                                std::to_string(state_dim_) + ", " + std::to_string(action_dim_) +
                                ", " + std::to_string(state_dim_));
  if (!t.x.allFinite() || !t.x_next.allFinite() || !t.u.allFinite() ||
      !std::isfinite(t.log_density) || !std::isfinite(t.r))
    throw std::invalid_argument("replay: sample with a non-finite value");
  if (size_ > 0) {
    const int last = phys(size_ - 1);
    if (flags_[std::size_t(last)] == 0) {
      const double gap = (Xn_.col(last) - t.x).norm();
      if (gap > 1e-9 * (1.0 + t.x.norm())) {
        flags_[std::size_t(last)] |= kBreak;
        ++discontinuities_;
      }
    }
  }
  int p;
  if (size_ < capacity_) {
    p = phys(size_);
    ++size_;
  } else {
    p = oldest_;
    oldest_ = (oldest_ + 1) % capacity_;
  }
  X_.col(p) = t.x;
  Xn_.col(p) = t.x_next;
  U_.col(p) = t.u;
  logp_[p] = t.log_density;
  r_[p] = t.r;
  flags_[std::size_t(p)] =
      std::uint8_t((t.terminal ? kTerminal : 0) | (t.time_limit ? kTimeLimit : 0));
  ++total_;
}

void ReplayBuffer::clear() {
  size_ = oldest_ = 0;
  std::fill(flags_.begin(), flags_.end(), std::uint8_t(0));
}

Transition ReplayBuffer::at(int i) const {
  if (i < 0 || i >= size_) throw std::out_of_range("replay: index out of range");
  const int p = phys(i);
  Transition t;
  t.x = X_.col(p);
  t.x_next = Xn_.col(p);
  t.u = U_.col(p);
  t.log_density = logp_[p];
  t.r = r_[p];
  t.terminal = flags_[std::size_t(p)] & kTerminal;
  t.time_limit = flags_[std::size_t(p)] & kTimeLimit;
  return t;
}

bool ReplayBuffer::ends_episode(int i) const { return flags_[std::size_t(phys(i))] != 0; }
bool ReplayBuffer::terminal(int i) const { return flags_[std::size_t(phys(i))] & kTerminal; }

int ReplayBuffer::window_length(int i, int K) const {
  if (i < 0 || i >= size_) throw std::out_of_range("replay: window start out of range");
  const int last_allowed = std::min(i + std::max(K, 0), size_ - 1);  // the newest sample
  int k = i;
  while (k < last_allowed && !ends_episode(k)) ++k;  // stop at the episode's end
  return k - i + 1;
}

void ReplayBuffer::window(int i, int K, Window& w) const {
  const int L = window_length(i, K);
  w.start = i;
  w.K = K;
  w.length = L;
  w.X.resize(state_dim_, L + 1);
  w.U.resize(action_dim_, L);
  w.log_density.resize(L);
  w.r.resize(L);
  for (int k = 0; k < L; ++k) {
    const int p = phys(i + k);
    w.X.col(k) = X_.col(p);
    w.U.col(k) = U_.col(p);
    w.log_density[k] = logp_[p];
    w.r[k] = r_[p];
  }
  const int pl = phys(i + L - 1);
  w.X.col(L) = Xn_.col(pl);
  w.last_terminal = flags_[std::size_t(pl)] & kTerminal;
}

void ReplayBuffer::batch(const std::vector<int>& idx, Batch& b) const {
  const Eigen::Index n = Eigen::Index(idx.size());
  b.X.resize(state_dim_, n);
  b.Xn.resize(state_dim_, n);
  b.U.resize(action_dim_, n);
  b.r.resize(n);
  b.terminal.resize(n);
  for (Eigen::Index c = 0; c < n; ++c) {
    const int i = idx[std::size_t(c)];
    if (i < 0 || i >= size_) throw std::out_of_range("replay: index out of range");
    const int p = phys(i);
    b.X.col(c) = X_.col(p);
    b.Xn.col(c) = Xn_.col(p);
    b.U.col(c) = U_.col(p);
    b.r[c] = r_[p];
    b.terminal[c] = (flags_[std::size_t(p)] & kTerminal) ? 1.0 : 0.0;
  }
}

int ReplayBuffer::draw_start(std::mt19937_64& rng) const {
  if (size_ < 1) throw std::logic_error("replay: draw from an empty database");
  return std::uniform_int_distribution<int>(0, size_ - 1)(rng);
}

}  // namespace bipedlab

// --- serialization (checkpoints) ---
namespace bipedlab {

namespace {
constexpr char kMagic[4] = {'B', 'L', 'R', 'B'};
constexpr std::uint8_t kStoredX = 0x80;  // the sample's x is in the stream (else x = prev x_next)

std::uint64_t fnv1a(const std::string& s, std::size_t n) {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (std::size_t i = 0; i < n; ++i) {
    h ^= std::uint8_t(s[i]);
    h *= 0x100000001b3ULL;
  }
  return h;
}

void put_u64(std::string& out, std::uint64_t v) {
  for (int k = 0; k < 8; ++k) out.push_back(char(std::uint8_t(v >> (8 * k))));
}
void put_u32(std::string& out, std::uint32_t v) {
  for (int k = 0; k < 4; ++k) out.push_back(char(std::uint8_t(v >> (8 * k))));
}
void put_double(std::string& out, double d) {
  std::uint64_t v;
  std::memcpy(&v, &d, sizeof v);
  put_u64(out, v);
}
template <class V>
void put_vec(std::string& out, const V& v) {
  for (Eigen::Index i = 0; i < v.size(); ++i) put_double(out, v[i]);
}

// reads from the serialized bytes, failing with the offset when they end early
struct Reader {
  const std::string& s;
  std::size_t pos = 0, end = 0;
  [[noreturn]] void fail(const std::string& what) const {
    throw std::invalid_argument("replay database: " + what + " (at byte " + std::to_string(pos) +
                                " of " + std::to_string(s.size()) + ")");
  }
  void need(std::size_t n) {
    if (end - pos < n) fail("truncated");
  }
  std::uint64_t u64() {
    need(8);
    std::uint64_t v = 0;
    for (int k = 0; k < 8; ++k)
      v |= std::uint64_t(std::uint8_t(s[pos + std::size_t(k)])) << (8 * k);
    pos += 8;
    return v;
  }
  std::uint32_t u32() {
    need(4);
    std::uint32_t v = 0;
    for (int k = 0; k < 4; ++k)
      v |= std::uint32_t(std::uint8_t(s[pos + std::size_t(k)])) << (8 * k);
    pos += 4;
    return v;
  }
  std::uint8_t u8() {
    need(1);
    return std::uint8_t(s[pos++]);
  }
  double number() {
    const std::uint64_t v = u64();
    double d;
    std::memcpy(&d, &v, sizeof d);
    if (!std::isfinite(d)) {
      pos -= 8;
      fail("non-finite value");
    }
    return d;
  }
  template <class V>
  void vec(V&& v) {
    for (Eigen::Index i = 0; i < v.size(); ++i) v[i] = number();
  }
};
}  // namespace

std::string ReplayBuffer::serialize() const {
  std::string out;
  const std::size_t per = std::size_t(1 + 8 * (2 * state_dim_ + action_dim_ + 2));
  out.reserve(48 + std::size_t(size_) * per);
  out.append(kMagic, 4);
  put_u32(out, kFormatVersion);
  put_u32(out, std::uint32_t(capacity_));
  put_u32(out, std::uint32_t(state_dim_));
  put_u32(out, std::uint32_t(action_dim_));
  put_u32(out, std::uint32_t(size_));
  put_u64(out, std::uint64_t(total_));
  put_u64(out, std::uint64_t(discontinuities_));
  const std::size_t xbytes = sizeof(double) * std::size_t(state_dim_);
  for (int i = 0; i < size_; ++i) {
    const int p = phys(i);
    const bool same_x =
        i > 0 && std::memcmp(X_.col(p).data(), Xn_.col(phys(i - 1)).data(), xbytes) == 0;
    out.push_back(char(flags_[std::size_t(p)] | (same_x ? 0 : kStoredX)));
    if (!same_x) put_vec(out, X_.col(p));
    put_vec(out, U_.col(p));
    put_double(out, logp_[p]);
    put_double(out, r_[p]);
    put_vec(out, Xn_.col(p));
  }
  put_u64(out, fnv1a(out, out.size()));
  return out;
}

void ReplayBuffer::deserialize(const std::string& bytes) {
  Reader rd{bytes, 0, bytes.size()};
  if (bytes.size() < 4 + 8 || std::memcmp(bytes.data(), kMagic, 4) != 0)
    rd.fail("not a serialized replay database (no BLRB magic)");
  rd.end = bytes.size() - 8;
  {
    Reader tail{bytes, rd.end, bytes.size()};
    if (tail.u64() != fnv1a(bytes, rd.end))
      throw std::invalid_argument("replay database: checksum mismatch (" +
                                  std::to_string(bytes.size()) + " bytes)");
  }
  rd.pos = 4;
  const std::uint32_t version = rd.u32();
  if (version != kFormatVersion)
    rd.fail("format version " + std::to_string(version) + ", expected " +
            std::to_string(kFormatVersion));
  const std::uint32_t cap = rd.u32(), sd = rd.u32(), ad = rd.u32(), n = rd.u32();
  if (cap != std::uint32_t(capacity_) || sd != std::uint32_t(state_dim_) ||
      ad != std::uint32_t(action_dim_))
    rd.fail("shape capacity " + std::to_string(cap) + ", state " + std::to_string(sd) +
            ", action " + std::to_string(ad) + "; this database has " + std::to_string(capacity_) +
            ", " + std::to_string(state_dim_) + ", " + std::to_string(action_dim_));
  if (n > cap) rd.fail(std::to_string(n) + " samples in a capacity of " + std::to_string(cap));
  const std::uint64_t total = rd.u64(), disc = rd.u64();
  if (total < n || total > (1ULL << 62) || disc > total)
    rd.fail("counters (added " + std::to_string(total) + ", breaks " + std::to_string(disc) +
            ") do not fit " + std::to_string(n) + " samples");
  // everything is read into new storage first: a failure leaves this database unchanged
  Eigen::MatrixXd X(state_dim_, capacity_), Xn(state_dim_, capacity_), U(action_dim_, capacity_);
  Eigen::VectorXd logp(capacity_), r(capacity_);
  std::vector<std::uint8_t> flags(std::size_t(capacity_), 0);
  for (int i = 0; i < int(n); ++i) {
    const std::uint8_t f = rd.u8();
    if (f & ~std::uint8_t(kStoredX | kTerminal | kTimeLimit | kBreak))
      rd.fail("unknown flags " + std::to_string(f) + " of sample " + std::to_string(i));
    if (f & kStoredX)
      rd.vec(X.col(i));
    else if (i == 0)
      rd.fail("the oldest sample has no state");
    else
      X.col(i) = Xn.col(i - 1);
    rd.vec(U.col(i));
    logp[i] = rd.number();
    r[i] = rd.number();
    rd.vec(Xn.col(i));
    flags[std::size_t(i)] = std::uint8_t(f & ~kStoredX);
  }
  if (rd.pos != rd.end) rd.fail(std::to_string(rd.end - rd.pos) + " bytes after the last sample");
  X_ = std::move(X);
  Xn_ = std::move(Xn);
  U_ = std::move(U);
  logp_ = std::move(logp);
  r_ = std::move(r);
  flags_ = std::move(flags);
  size_ = int(n);
  oldest_ = 0;
  total_ = (long long)total;
  discontinuities_ = (long long)disc;
}

}  // namespace bipedlab
