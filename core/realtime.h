// realtime: real-time scheduling for the resident's timing-critical threads (the 100 Hz control
// loop, the server's sender) — SCHED_FIFO at a priority, the process's memory locked, a CPU of
// their own — each where the system allows it, falling back to normal scheduling and saying so
#pragma once

#include <string>

namespace bipedlab {

// mlockall(MCL_CURRENT | MCL_FUTURE): no page fault in the loop. "" on success, else why not
std::string lock_memory();

// the calling thread: SCHED_FIFO at `priority` (1..99; 0 leaves its scheduling alone) and
// pinned to `cpu` (-1: any). What it got, e.g. "SCHED_FIFO 40 on CPU 1", or "normal scheduling
// (SCHED_FIFO 40: Operation not permitted)"; never throws
std::string make_thread_realtime(int priority, int cpu);

}  // namespace bipedlab
