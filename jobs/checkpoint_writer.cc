#include "jobs/checkpoint_writer.h"

#include <chrono>
#include <exception>
#include <utility>

namespace bipedlab {

CheckpointWriter::CheckpointWriter() : thread_([this] { loop(); }) {}

CheckpointWriter::~CheckpointWriter() {
  {
    std::unique_lock<std::mutex> lk(mu_);
    cv_.wait(lk, [&] { return !busy_; });
    quit_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

bool CheckpointWriter::submit(Job job, std::string* why) {
  std::unique_lock<std::mutex> lk(mu_);
  cv_.wait(lk, [&] { return !busy_; });
  if (failed(why)) return false;
  job_ = std::move(job);
  busy_ = true;
  lk.unlock();
  cv_.notify_all();
  return true;
}

bool CheckpointWriter::flush(std::string* why) {
  std::unique_lock<std::mutex> lk(mu_);
  cv_.wait(lk, [&] { return !busy_; });
  return !failed(why);
}

double CheckpointWriter::busy_seconds() const {
  std::lock_guard<std::mutex> lk(mu_);
  return busy_s_;
}

bool CheckpointWriter::failed(std::string* why) const {
  if (failed_ && why) *why = error_;
  return failed_;
}

void CheckpointWriter::loop() {
  std::unique_lock<std::mutex> lk(mu_);
  for (;;) {
    cv_.wait(lk, [&] { return quit_ || busy_; });
    if (!busy_) return;  // quit with nothing outstanding
    Job job = std::move(job_);
    job_ = nullptr;
    lk.unlock();
    run_one(job);
    lk.lock();
    busy_ = false;
    cv_.notify_all();
  }
}

void CheckpointWriter::run_one(Job& job) {
  const auto t = std::chrono::steady_clock::now();
  std::string why;
  bool ok = false;
  try {
    ok = job(&why);
  } catch (const std::exception& e) {
    why = e.what();
  } catch (...) {
    why = "an unknown exception";
  }
  if (!ok && why.empty()) why = "the write failed";
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
  std::lock_guard<std::mutex> lk(mu_);
  busy_s_ += s;
  if (!ok && !failed_) {
    failed_ = true;
    error_ = why;
  }
}

}  // namespace bipedlab
