/* pool.h - runs one task on several threads at once. */
#ifndef SDFC_POOL_H
#define SDFC_POOL_H

#include <stdint.h>

typedef void (*pool_task)(void *arg, int worker);

/* Cores online, at least 1. */
int pool_cores(void);

/* Runs task(arg, w) for w = 0 .. workers-1 concurrently (w = 0 on the calling thread)
 * and returns when all have returned. A worker whose thread cannot be started is
 * skipped, so the task must share its work through a counter rather than by worker
 * index. Returns the number of workers that ran (>= 1). */
int pool_run(int workers, pool_task task, void *arg);

/* The calling thread's CPU time in nanoseconds (the --stats time shares: CPU time, so
 * a busy machine's preemption does not count; a system call, so only stats renders
 * read it). */
uint64_t pool_cpu_ns(void);

#endif
