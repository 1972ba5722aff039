#include "core/realtime.h"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>

#include <cerrno>
#include <cstring>

namespace bipedlab {

std::string lock_memory() {
  if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) return "";
  return std::strerror(errno);
}

std::string make_thread_realtime(int priority, int cpu) {
  std::string got, failed;
  if (priority > 0) {
    sched_param p{};
    p.sched_priority = priority;
    const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &p);
    if (rc == 0)
      got = "SCHED_FIFO " + std::to_string(priority);
    else
      failed = "SCHED_FIFO " + std::to_string(priority) + ": " + std::strerror(rc);
  }
  if (got.empty()) got = "normal scheduling";
  if (cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(cpu, &set);
    const int rc = pthread_setaffinity_np(pthread_self(), sizeof set, &set);
    if (rc == 0)
      got += " on CPU " + std::to_string(cpu);
    else
      failed += std::string(failed.empty() ? "" : "; ") + "CPU " + std::to_string(cpu) + ": " +
                std::strerror(rc);
  }
  return failed.empty() ? got : got + " (" + failed + ")";
}

}  // namespace bipedlab
