/* Names of one generated controller for the drivers in csrc/ (bench, fuzz, firmware main):
 * compile with -DMAC_BENCH_NAME=<name> -DMAC_BENCH_UPPER=<NAME> -DMAC_BENCH_HEADER='"<name>.h"'
 * (mac.build.driver_defines). */
#ifndef MAC_DRIVER_H
#define MAC_DRIVER_H
#include MAC_BENCH_HEADER

#define CAT2(a, b) a##b
#define CAT(a, b) CAT2(a, b)
#define FN(x) CAT(MAC_BENCH_NAME, CAT(_, x))       /* <name>_x */
#define WORK CAT(MAC_BENCH_NAME, _work)            /* <name>_work */
#define K(x) CAT(MAC_BENCH_UPPER, CAT(_, x))       /* <NAME>_x */
#define NQ_ K(NQ)
#define NY_ K(NY)
#define NV_ K(NV)  /* the columns of beta (NY, or both arms' channels: leader_follower) */
#define NU_ K(NU)
#define NX_ K(NX)
#define NREF_ K(NREF)
#define RMAX_ K(RMAX)
#define NMEAS_ K(NMEAS)
/* <name>_step exists for the relative-degree-2 laws whose state is (q, qd) and that read no
 * sensors; the drivers use
 * step_x otherwise (x = [q, qd, xe], ref row i = y_i, y_i', ..., y_i^(RMAX)) */
#if K(RMAX) == 2 && K(NX) == 2 * K(NQ) && K(NMEAS) == 0
#define MAC_DRIVER_HAS_STEP 1
#else
#define MAC_DRIVER_HAS_STEP 0
#endif
typedef CAT(MAC_BENCH_NAME, _real) mac_real;       /* the controller's real type */
#endif
