// experience_replay: the database of the actor-critic with experience replay (thesis §2.4,
// Algorithm 1): a ring of the N most recent samples ⟨x_t, u_t, ln π(u_t | x_t; θ_t) at sampling,
// r_t, x_{t+1}, terminal, time limit⟩ with episode boundaries. Columns of preallocated matrices:
// adding a sample never allocates, and a replay window is a block copy.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

namespace bipedlab {

struct Transition {
  Eigen::VectorXd x;         // x_t
  Eigen::VectorXd u;         // the actor's action u_θ,t (the optimization space, 8 in the robot)
  double log_density = 0.0;  // ln π(u_t | x_t; θ_t) when it was drawn
  double r = 0.0;            // r_t
  Eigen::VectorXd x_next;    // x_{t+1}
  bool terminal = false;     // the episode ended in a terminal state (a fall): V(x_{t+1}) = 0
  bool time_limit = false;   // the episode was cut (time limit, operator): bootstrap V(x_{t+1})
  bool ends_episode() const { return terminal || time_limit; }
};

class ReplayBuffer {
 public:
  ReplayBuffer() = default;
  // throws std::invalid_argument for sizes < 1
  ReplayBuffer(int capacity, int state_dim, int action_dim);

  // appends, dropping the oldest sample when full. Throws std::invalid_argument on wrong sizes
  // or non-finite values. Within an episode a sample's x must be its predecessor's x_next; when
  // it is not, the predecessor is marked as a break (windows stop there, bootstrapping as at a
  // time limit) and discontinuities() counts it.
  void add(const Transition& t);
  void clear();

  int capacity() const { return capacity_; }
  int size() const { return size_; }
  int state_dim() const { return state_dim_; }
  int action_dim() const { return action_dim_; }
  long long total_added() const { return total_; }
  long long discontinuities() const { return discontinuities_; }

  // logical index: 0 = oldest, size() − 1 = newest
  Transition at(int i) const;
  bool ends_episode(int i) const;  // terminal, time limit or break
  bool terminal(int i) const;

  // the length L of the window starting at i for a drawn K: k = 0..K, cut after the sample that
  // ends its episode and at the newest sample (L = min(K + 1, ...) ≥ 1)
  int window_length(int i, int K) const;

  // a window's data, copied out of the ring (the optimisation thread computes on it unlocked)
  struct Window {
    int start = 0, length = 0, K = 0;
    // state_dim × (L + 1): x_i .. x_{i+L−1}, then x_{i+L} = the last sample's x_next
    Eigen::MatrixXd X;
    Eigen::MatrixXd U;            // action_dim × L
    Eigen::VectorXd log_density;  // L, at sampling
    Eigen::VectorXd r;            // L
    bool last_terminal = false;   // V(x_{i+L}) = 0
  };
  void window(int i, int K, Window& w) const;

  // a minibatch of single samples (learn/td3.h), copied out of the ring: column c is the sample
  // at logical index idx[c]; terminal 1 where it ended its episode in a fall (no bootstrap)
  struct Batch {
    Eigen::MatrixXd X, U, Xn;  // x_t, u_t, x_{t+1}
    Eigen::VectorXd r, terminal;
  };
  // throws std::out_of_range on an index outside [0, size())
  void batch(const std::vector<int>& idx, Batch& b) const;

  // uniform over the stored samples (Algorithm 1, line 10); size() must be > 0
  int draw_start(std::mt19937_64& rng) const;

  // checkpoints (docs/experiment-db.md): the stored samples oldest first with their episode
  // flags and the counters, as compact little-endian binary ("BLRB", format version
  // kFormatVersion, FNV-1a checksum at the end); a sample whose x is bit for bit its
  // predecessor's x_next stores it once. The logical order is kept, so the replay draws of a
  // restored database are those of the original.
  static constexpr std::uint32_t kFormatVersion = 1;
  std::string serialize() const;
  // replaces the contents with a serialized database of this capacity and these dimensions;
  // throws std::invalid_argument naming what is wrong (magic, version, shape, length, flags,
  // checksum, a non-finite value) and then leaves the database unchanged
  void deserialize(const std::string& bytes);

 private:
  int phys(int i) const { return (oldest_ + i) % capacity_; }
  enum : std::uint8_t { kTerminal = 1, kTimeLimit = 2, kBreak = 4 };

  int capacity_ = 0, state_dim_ = 0, action_dim_ = 0;
  int size_ = 0, oldest_ = 0;
  long long total_ = 0, discontinuities_ = 0;
  Eigen::MatrixXd X_, Xn_, U_;
  Eigen::VectorXd logp_, r_;
  std::vector<std::uint8_t> flags_;
};

}  // namespace bipedlab
