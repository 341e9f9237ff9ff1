/* Per-tick timing of a generated controller: <name>_step on a stream of states, as in the
 * Pinocchio reference of csrc/reference/mac_reference.cpp (q[0] nudged by 1e-9 every tick so
 * nothing is cached).  Build: cc -O3 -march=native -DMAC_BENCH_NAME=puma560 -DMAC_BENCH_UPPER=PUMA560 -DMAC_BENCH_HEADER='"puma560.h"'
 * Prints: median per-tick time over repeated batches, in microseconds. */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "mac_driver.h"


static double now_us(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec * 1e6 + ts.tv_nsec * 1e-3;
}

static int cmp(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

int main(int argc, char **argv) {
  long n = argc > 1 ? atol(argv[1]) : 200000, k;
  int reps = argc > 2 ? atoi(argv[2]) : 7, r, i;
  static WORK w;
  mac_real q[NQ_], qd[NQ_], yd[NY_], ydd[NY_], yddd[NY_], tau[NU_];
  double times[64], sink = 0;
  unsigned s = 12345u;
  if (reps > 64) reps = 64;
  for (i = 0; i < NQ_; ++i) {
    s = s * 1103515245u + 12345u; q[i] = (mac_real)(((s >> 8) % 2000) / 1000.0 - 1.0);
    s = s * 1103515245u + 12345u; qd[i] = (mac_real)(((s >> 8) % 2000) / 1000.0 - 1.0);
  }
  for (i = 0; i < NY_; ++i) { yd[i] = (mac_real)0.1 * i; ydd[i] = 0; yddd[i] = (mac_real)0.01 * i; }
  FN(init)(&w);
  for (k = 0; k < n / 10; ++k) { q[0] += (mac_real)1e-9; FN(step)(&w, 0, q, qd, yd, ydd, yddd, tau); sink += tau[0]; }
  for (r = 0; r < reps; ++r) {
    double t0 = now_us();
    for (k = 0; k < n; ++k) { q[0] += (mac_real)1e-9; FN(step)(&w, 0, q, qd, yd, ydd, yddd, tau); sink += tau[0]; }
    times[r] = (now_us() - t0) / n;
  }
  qsort(times, reps, sizeof(double), cmp);
  printf("step_tick_us=%.4f (checksum %.6g)\n", times[reps / 2], sink);
  return 0;
}
