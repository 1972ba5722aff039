// checkpoint_writer: an experiment's checkpoints written off the control path
// (docs/experiment-db.md). One background thread runs the jobs handed to it, in order, one at a
// time. At most one job is outstanding: handing over the next while the writer is still busy
// waits for it (back-pressure: memory holds one snapshot, never a queue). The first failure is
// kept; the jobs handed over after it are not run (a checkpoint never commits after one that
// failed), and every later submit and flush return it.
#pragma once

#include <condition_variable>
#include <functional>
#include <mutex>
#include <string>
#include <thread>

namespace bipedlab {

class CheckpointWriter {
 public:
  // one checkpoint's write: false (with the reason) or an exception is a failure
  using Job = std::function<bool(std::string* why)>;

  CheckpointWriter();
  ~CheckpointWriter();  // flushes (the outstanding job is written) and joins
  CheckpointWriter(const CheckpointWriter&) = delete;
  CheckpointWriter& operator=(const CheckpointWriter&) = delete;

  // waits until the previous job is done, then hands `job` over; false with the first
  // failure's reason (then `job` is not run)
  bool submit(Job job, std::string* why);
  // waits until every job handed over is done; false with the first failure's reason
  bool flush(std::string* why);
  // the writer thread's own time in jobs so far (a flush first makes it the total)
  double busy_seconds() const;

 private:
  void loop();
  void run_one(Job& job);               // runs a job outside the lock, keeping its time and failure
  bool failed(std::string* why) const;  // with mu_ held

  mutable std::mutex mu_;
  std::condition_variable cv_;
  Job job_;            // the outstanding job (empty: none)
  bool busy_ = false;  // a job is handed over or running
  bool quit_ = false;
  bool failed_ = false;
  std::string error_;
  double busy_s_ = 0.0;
  std::thread thread_;  // last: started once the rest is constructed
};

}  // namespace bipedlab
