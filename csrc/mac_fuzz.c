/* Fuzz driver for a generated controller (built with -fsanitize=address,undefined by the
 * tests): drives <name>_step (step_x for the laws without one) with random, extreme and invalid inputs and checks that
 * it never crashes, never writes a NaN or inf torque, and returns the right status; then
 * <name>_feedback (feedback_x) at the same state (finite alpha, beta, z; non-finite inputs flagged).
 * Build: cc -DMAC_BENCH_NAME=puma560 -DMAC_BENCH_UPPER=PUMA560 -DMAC_BENCH_HEADER='"puma560.h"'
 * Usage: fuzz N [singular q (NQ values)] -> prints counts of each status, exit 1 on a failure. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include "mac_driver.h"


static unsigned long long rng = 88172645463325252ULL;
static double urand(void) { /* xorshift64, uniform in [0, 1) */
  rng ^= rng << 13; rng ^= rng >> 7; rng ^= rng << 17;
  return (double)(rng >> 11) / 9007199254740992.0;
}
static double pick_special(void) {
  static const double v[] = {0.0, -0.0, 1e30, -1e30, 1e300, -1e300, 1e-300, 5e-324};
  double r = urand();
  if (r < 0.2) return NAN;
  if (r < 0.35) return INFINITY;
  if (r < 0.5) return -INFINITY;
  return v[(int)(urand() * 8) % 8];
}
/* finite from the bit pattern of the double: also under -ffast-math, which folds isfinite() */
static int finite1(double x) {
  union { double f; unsigned long long u; } v;
  v.f = x;
  return (v.u & 0x7ff0000000000000ULL) != 0x7ff0000000000000ULL;
}
static int finite_all(const mac_real *x, int n) {
  int i;
  for (i = 0; i < n; ++i) if (!finite1((double)x[i])) return 0;
  return 1;
}

#if MAC_DRIVER_HAS_STEP
#define STEP(wp, t, x, tau) FN(step)(wp, t, x, (x) + NQ_, yd, ydd, yddd, tau)
#define FEEDBACK(wp, x) FN(feedback)(wp, x, (x) + NQ_, alpha, beta, z)
#else
#define STEP(wp, t, x, tau) FN(step_x)(wp, t, x, ref, NMEAS_ ? meas : 0, tau)
#define FEEDBACK(wp, x) FN(feedback_x)(wp, x, alpha, beta, z)
#endif

int main(int argc, char **argv) {
  long n = argc > 1 ? atol(argv[1]) : 10000, k;
  static WORK w;
  mac_real x[NX_], yd[NY_], ydd[NY_], yddd[NY_], ref[NREF_], tau[NU_], meas[NMEAS_ > 0 ? NMEAS_ : 1];
  mac_real alpha[NU_], beta[NU_ * NV_], z[K(NZ)];
  mac_real *arrays[5];
  int sizes[5] = {NX_, NY_, NY_, NY_, NMEAS_};
  long counts[512] = {0}, fcounts[512] = {0}, failures = 0, injected = 0;
  int i, j, s;
  arrays[0] = x; arrays[1] = yd; arrays[2] = ydd; arrays[3] = yddd; arrays[4] = meas;
  FN(init)(&w);
  for (k = 0; k < n; ++k) {
    int kind = (int)(k % 4), bad = 0, xbad = 0, mbad = 0;
    for (i = 0; i < NQ_; ++i) { x[i] = (mac_real)(6.3 * urand() - 3.15); x[NQ_ + i] = (mac_real)(10 * urand() - 5); }
    for (i = 2 * NQ_; i < NX_; ++i) x[i] = (mac_real)(10 * urand() - 5); /* currents, motor angles, rates */
    for (i = 0; i < NY_; ++i) { yd[i] = (mac_real)(2 * urand() - 1); ydd[i] = (mac_real)(2 * urand() - 1); yddd[i] = (mac_real)(20 * urand() - 10); }
    /* wrenches: mostly none (free space) or up to 100 N / 10 N m, sometimes a sensor's noise */
    for (i = 0; i < NMEAS_; ++i) meas[i] = (mac_real)(urand() < 0.3 ? 0.0 : (i % 6 < 3 ? 200 : 20) * (urand() - 0.5));
    if (kind == 1) { /* one invalid or extreme entry somewhere */
      int a = (int)(urand() * (NMEAS_ ? 5 : 4)) % (NMEAS_ ? 5 : 4);
      double v = pick_special();
      arrays[a][(int)(urand() * sizes[a]) % sizes[a]] = (mac_real)v;
      bad = !finite1((double)(mac_real)v);
      xbad = bad && a == 0;
      mbad = bad && a == 4;
      injected += bad;
    } else if (kind == 2) { /* huge but finite everything */
      for (i = 0; i < NQ_; ++i) x[NQ_ + i] = (mac_real)(1e15 * (urand() - 0.5));
      for (i = 0; i < NMEAS_; ++i) meas[i] = (mac_real)(1e15 * (urand() - 0.5));
    } else if (kind == 3 && argc > 1 + NQ_) { /* near a given singular configuration */
      for (i = 0; i < NQ_; ++i) x[i] = (mac_real)(atof(argv[2 + i]) + 1e-9 * (urand() - 0.5));
    }
    for (i = 0; i < NY_; ++i) /* step_x's rows: yd, yd', yd'', then random higher derivatives */
      for (j = 0; j <= RMAX_; ++j)
        ref[i * (RMAX_ + 1) + j] = j == 0 ? yd[i] : j == 1 ? ydd[i] : j == 2 ? yddd[i] : (mac_real)(20 * urand() - 10);
    s = STEP(&w, (mac_real)(k * 1e-3), x, tau);
    if (s < 0 || s > 511) { printf("bad status %d at %ld\n", s, k); ++failures; continue; }
    counts[s]++;
    if (!finite_all(tau, NU_)) { printf("non-finite torque at %ld (status %d)\n", k, s); ++failures; }
#if K(NS) > 0 /* a direct law's persistent state (002's integral, 003's estimates): never non-finite */
    if (!finite_all(w.state, K(NS))) { printf("non-finite persistent state at %ld (status %d)\n", k, s); ++failures; }
#endif
    if (bad && !(s & K(NONFINITE_INPUT))) { printf("missed a non-finite input at %ld\n", k); ++failures; }
    /* a held torque says so, and a damped one is fresh; a non-finite sensor value alone is
     * replaced by the contact model's (a fresh torque) */
    if ((s & K(NONFINITE_INTERNAL) || (s & K(NONFINITE_INPUT) && !mbad)) && !(s & K(HELD))) { printf("unmarked hold at %ld\n", k); ++failures; }
    if ((s & K(HELD)) && (s & K(SINGULAR))) { printf("held and damped at %ld\n", k); ++failures; }
    /* the feedback at the same state: finite, and a non-finite state flagged */
    s = FEEDBACK(&w, x);
    if (s < 0 || s > 511) { printf("bad feedback status %d at %ld\n", s, k); ++failures; continue; }
    fcounts[s]++;
    if (!finite_all(alpha, NU_) || !finite_all(beta, NU_ * NV_) || !finite_all(z, K(NZ))) {
      printf("non-finite feedback at %ld (status %d)\n", k, s); ++failures;
    }
    if (xbad && !(s & K(NONFINITE_INPUT))) { printf("feedback missed a non-finite input at %ld\n", k); ++failures; }
  }
  if (STEP(0, 0, x, tau) != K(BAD_ARGUMENT)) { printf("null work accepted\n"); ++failures; }
  if (FN(step_x)(&w, 0, 0, ref, 0, tau) != K(BAD_ARGUMENT)) { printf("null x accepted\n"); ++failures; }
  if (NMEAS_ > 0 && FN(step_x)(&w, 0, x, ref, 0, tau) != K(BAD_ARGUMENT)) { printf("null meas accepted\n"); ++failures; }
  for (i = 0; i < 512; ++i) if (counts[i]) printf("status %d: %ld\n", i, counts[i]);
  for (i = 0; i < 512; ++i) if (fcounts[i]) printf("feedback status %d: %ld\n", i, fcounts[i]);
  printf("non-finite inputs %ld\n", injected);
  printf("failures %ld\n", failures);
  return failures ? 1 : 0;
}
