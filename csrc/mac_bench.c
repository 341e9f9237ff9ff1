/* Per-tick timing of a generated controller: <name>_step (step_x for the laws without one) on a
 * stream of states, as in the
 * Pinocchio reference of csrc/reference/mac_reference.cpp (q[0] nudged by 1e-9 every tick so
 * nothing is cached).  Build: cc -O3 -march=native -DMAC_BENCH_NAME=puma560 -DMAC_BENCH_UPPER=PUMA560 -DMAC_BENCH_HEADER='"puma560.h"'
 * Prints: median per-tick time over repeated batches, in microseconds, and the OR of every
 * tick's status bits (0: every tick ran the exact law, no damped, held or clipped path). */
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

/* the references as step_x reads them: row i = yd, yd', yd'', 0, ... */
static void ref_rows(const mac_real *yd, const mac_real *ydd, const mac_real *yddd, mac_real *ref) {
  int i, j;
  for (i = 0; i < NY_; ++i)
    for (j = 0; j <= RMAX_; ++j)
      ref[i * (RMAX_ + 1) + j] = j == 0 ? yd[i] : j == 1 ? ydd[i] : j == 2 ? yddd[i] : 0;
}

#if MAC_DRIVER_HAS_STEP
#define TICK() FN(step)(&w, 0, x, x + NQ_, yd, ydd, yddd, tau)
#else
#define TICK() FN(step_x)(&w, 0, x, ref, NMEAS_ ? meas : 0, tau)
#endif

int main(int argc, char **argv) {
  long n = argc > 1 ? atol(argv[1]) : 200000, k;
  int reps = argc > 2 ? atoi(argv[2]) : 7, r, i;
  static WORK w;
  mac_real x[NX_], yd[NY_], ydd[NY_], yddd[NY_], ref[NREF_], tau[NU_], meas[NMEAS_ > 0 ? NMEAS_ : 1];
  double times[64], sink = 0;
  unsigned s = 12345u, status = 0;
  if (reps > 64) reps = 64;
  for (i = 0; i < NQ_; ++i) { /* q, qd: the same stream as the reference's */
    s = s * 1103515245u + 12345u; x[i] = (mac_real)(((s >> 8) % 2000) / 1000.0 - 1.0);
    s = s * 1103515245u + 12345u; x[NQ_ + i] = (mac_real)(((s >> 8) % 2000) / 1000.0 - 1.0);
  }
  for (i = 2 * NQ_; i < NX_; ++i) { /* the state beyond (q, qd): currents, motor angles and rates */
    s = s * 1103515245u + 12345u; x[i] = (mac_real)(((s >> 8) % 2000) / 1000.0 - 1.0);
  }
  for (i = 0; i < NY_; ++i) { yd[i] = (mac_real)0.1 * i; ydd[i] = 0; yddd[i] = (mac_real)0.01 * i; }
  ref_rows(yd, ydd, yddd, ref);
  /* every wrist sensor reads 10 N along z and a small moment: the contact branch */
  for (i = 0; i < NMEAS_; ++i) meas[i] = (mac_real)(i % 6 == 2 ? 10.0 : i % 6 >= 3 ? 0.1 : 0.0);
  (void)meas;
  FN(init)(&w);
  for (k = 0; k < n / 10; ++k) { x[0] += (mac_real)1e-9; status |= (unsigned)TICK(); sink += tau[0]; }
  for (r = 0; r < reps; ++r) {
    double t0 = now_us();
    for (k = 0; k < n; ++k) { x[0] += (mac_real)1e-9; status |= (unsigned)TICK(); sink += tau[0]; }
    times[r] = (now_us() - t0) / n;
  }
  qsort(times, reps, sizeof(double), cmp);
  printf("step_tick_us=%.4f (checksum %.6g) status_or=%u\n", times[reps / 2], sink, status);
  return 0;
}
