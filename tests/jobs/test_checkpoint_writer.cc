// The checkpoint writer (jobs/checkpoint_writer.h): its jobs run in the order handed over, one
// at a time, with at most one outstanding; a flush and the destructor wait for them; the first
// failure (false or an exception) is returned by every later submit and flush, and no job
// handed over after it runs.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "jobs/checkpoint_writer.h"

using namespace bipedlab;

namespace {
// a job that sleeps a little (the writer is behind), then notes its index
CheckpointWriter::Job noting(std::vector<int>& done, std::atomic<int>& running,
                             std::atomic<int>& finished, int i) {
  return [&done, &running, &finished, i](std::string*) {
    EXPECT_EQ(running.fetch_add(1), 0) << "two jobs at once";
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    done.push_back(i);
    running.fetch_sub(1);
    finished.fetch_add(1);
    return true;
  };
}
}  // namespace

TEST(CheckpointWriter, RunsTheJobsInOrderOneAtATimeAndFlushWaitsForThem) {
  std::vector<int> done;  // read only after a flush
  std::atomic<int> running{0}, finished_jobs{0};
  auto finished = [&] { return finished_jobs.load(); };
  CheckpointWriter w;
  std::string why;
  for (int i = 0; i < 20; ++i) {
    ASSERT_TRUE(w.submit(noting(done, running, finished_jobs, i), &why)) << why;
    // back-pressure: once submit returns, at most the job just handed over is outstanding
    EXPECT_GE(finished(), i) << "more than one job outstanding";
  }
  ASSERT_TRUE(w.flush(&why)) << why;
  ASSERT_EQ(done.size(), 20u);
  for (int i = 0; i < 20; ++i) EXPECT_EQ(done[std::size_t(i)], i);
  EXPECT_GT(w.busy_seconds(), 0.05);
  EXPECT_TRUE(w.flush(&why));  // nothing outstanding: at once
}

TEST(CheckpointWriter, TheDestructorWritesTheOutstandingJob) {
  auto written = std::make_shared<std::atomic<bool>>(false);
  {
    CheckpointWriter w;
    std::string why;
    ASSERT_TRUE(w.submit(
        [written](std::string*) {
          std::this_thread::sleep_for(std::chrono::milliseconds(50));
          *written = true;
          return true;
        },
        &why));
  }
  EXPECT_TRUE(*written);
}

TEST(CheckpointWriter, AFailureIsReturnedByTheNextSubmitAndFlushAndStopsTheWrites) {
  CheckpointWriter w;
  std::string why;
  int ran = 0;
  ASSERT_TRUE(w.submit([&](std::string*) { return ++ran > 0; }, &why));
  ASSERT_TRUE(w.submit(
      [&](std::string* e) {
        ++ran;
        *e = "database or disk is full";
        return false;
      },
      &why));
  // the failure is the writer's: the next hand-over learns it and its job never runs
  EXPECT_FALSE(w.submit([&](std::string*) { return ++ran > 0; }, &why));
  EXPECT_EQ(why, "database or disk is full");
  EXPECT_EQ(ran, 2);
  why.clear();
  EXPECT_FALSE(w.flush(&why));
  EXPECT_EQ(why, "database or disk is full");
  EXPECT_FALSE(w.submit([&](std::string*) { return ++ran > 0; }, &why));
  EXPECT_EQ(ran, 2);
}

TEST(CheckpointWriter, AnExceptionIsAFailureWithItsMessage) {
  CheckpointWriter w;
  std::string why;
  ASSERT_TRUE(
      w.submit([](std::string*) -> bool { throw std::runtime_error("SQLite: I/O error"); }, &why));
  EXPECT_FALSE(w.flush(&why));
  EXPECT_EQ(why, "SQLite: I/O error");
  // a false without a reason still says something
  CheckpointWriter v;
  ASSERT_TRUE(v.submit([](std::string*) { return false; }, &why));
  EXPECT_FALSE(v.flush(&why));
  EXPECT_EQ(why, "the write failed");
}
