/* NUMA for the frame path: how many memory nodes have CPUs, pinning a
 * thread to one node's CPUs, and where a buffer's pages are (the check
 * that slot memory lives on its bricks' nodes).  libnuma; a machine or
 * kernel without NUMA is one node. */
#include "trex_reader.h"

#include <errno.h>
#include <numa.h>
#include <numaif.h>
#include <pthread.h>
#include <sched.h>
#include <stdint.h>
#include <stdlib.h>
#include <unistd.h>

/* The nodes with CPUs, in order (node numbers), at most cap; their count. */
static int cpu_nodes(int *out, int cap)
{
    if (numa_available() < 0)
        return 0;
    int n = 0, max = numa_max_node();
    struct bitmask *cpus = numa_allocate_cpumask();
    if (!cpus)
        return 0;
    for (int node = 0; node <= max && n < cap; node++) {
        if (numa_node_to_cpus(node, cpus) < 0)
            continue;
        if (numa_bitmask_weight(cpus) > 0)
            out[n++] = node;
    }
    numa_free_cpumask(cpus);
    return n;
}

int trex_numa_nodes(int *nodes, int cap)
{
    int n = cpu_nodes(nodes, cap);
    if (n < 1) {
        if (cap > 0)
            nodes[0] = -1; /* one node, no NUMA */
        return 1;
    }
    return n;
}

int trex_numa_pin(int node)
{
    if (node < 0 || numa_available() < 0)
        return 0;
    struct bitmask *cpus = numa_allocate_cpumask();
    if (!cpus)
        return -ENOMEM;
    int rc = numa_node_to_cpus(node, cpus) < 0 ? -errno : 0;
    if (rc == 0) {
        cpu_set_t set;
        CPU_ZERO(&set);
        for (unsigned c = 0; c < cpus->size && c < CPU_SETSIZE; c++)
            if (numa_bitmask_isbitset(cpus, c))
                CPU_SET(c, &set);
        rc = -pthread_setaffinity_np(pthread_self(), sizeof set, &set);
    }
    numa_free_cpumask(cpus);
    return rc;
}

int trex_numa_misplaced(const void *addr, size_t len, int node, uint64_t *checked)
{
    *checked = 0;
    if (node < 0 || numa_available() < 0 || !len)
        return 0;
    long pg = sysconf(_SC_PAGESIZE);
    uintptr_t a = (uintptr_t)addr & ~(uintptr_t)(pg - 1), end = (uintptr_t)addr + len;
    size_t n = (end - a + (size_t)pg - 1) / (size_t)pg;
    void **pages = malloc(n * sizeof *pages);
    int *status = malloc(n * sizeof *status);
    if (!pages || !status) {
        free(pages);
        free(status);
        return -ENOMEM;
    }
    for (size_t i = 0; i < n; i++)
        pages[i] = (void *)(a + i * (size_t)pg);
    /* nodes NULL: where each page is, in status (move_pages(2)) */
    int misplaced = 0;
    if (numa_move_pages(0, (unsigned long)n, pages, NULL, status, 0) < 0)
        misplaced = -errno;
    else
        for (size_t i = 0; i < n; i++)
            misplaced += status[i] != node; /* (-ENOENT: not faulted in: misplaced too) */
    if (misplaced >= 0)
        *checked = n;
    free(pages);
    free(status);
    return misplaced;
}
