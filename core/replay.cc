#include "core/replay.h"

#include <algorithm>
#include <cmath>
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

int ReplayBuffer::draw_start(std::mt19937_64& rng) const {
  if (size_ < 1) throw std::logic_error("replay: draw from an empty database");
  return std::uniform_int_distribution<int>(0, size_ - 1)(rng);
}

}  // namespace bipedlab
