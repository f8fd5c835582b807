/* pool.c - the render's worker threads: started per render, joined before it returns.
 *
 * A render lasts milliseconds to seconds, so starting its threads (tens of microseconds
 * each) costs nothing measurable and keeps no threads alive between renders.
 */
#define _POSIX_C_SOURCE 200809L
#include <pthread.h>
#include <time.h>
#include <stdlib.h>
#include <unistd.h>

#include "pool.h"

typedef struct pool_worker {
    pool_task task;
    void *arg;
    int index;
} pool_worker;

static void *pool_thread(void *p) {
    pool_worker *w = p;
    w->task(w->arg, w->index);
    return NULL;
}

int pool_cores(void) {
    long n = sysconf(_SC_NPROCESSORS_ONLN);
    return n >= 1 ? (int)n : 1;
}

int pool_run(int workers, pool_task task, void *arg) {
    pthread_t *threads = NULL;
    pool_worker *slots = NULL;
    if (workers > 1) {
        threads = malloc(sizeof *threads * (size_t)workers);
        slots = malloc(sizeof *slots * (size_t)workers);
    }
    int started = 0;
    if (threads && slots) {
        for (int w = 1; w < workers; w++) {
            slots[started] = (pool_worker){task, arg, w};
            if (pthread_create(&threads[started], NULL, pool_thread, &slots[started]) != 0)
                break;
            started++;
        }
    }
    task(arg, 0);
    for (int i = 0; i < started; i++)
        pthread_join(threads[i], NULL);
    free(threads);
    free(slots);
    return started + 1;
}

uint64_t pool_cpu_ns(void) {
    struct timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return (uint64_t)ts.tv_sec * 1000000000u + (uint64_t)ts.tv_nsec;
}
