/* mac runtime: the part of every generated controller.
 *
 * mac.emit assembles a controller's runtime (OUTDIR/c/mac_runtime.inc, included once by the
 * generated <name>_runtime.c after <name>_config.h, which defines the MAC_* macros: sizes,
 * symbol names, and the constant tables) from parts: this file, then its law's tick
 * (csrc/mac_linearizing.inc for an exact linearization, csrc/mac_direct.inc for a direct law),
 * then the parts that fill the tick's slots, the law's own (mac/laws/<law>/runtime.inc) and the
 * shared ones its flags select (csrc/mac_xe.inc, mac_meas.inc, mac_contact.inc,
 * mac_force_integral.inc); see mac.emit.runtime_source and mac.laws.protocol.Law.runtime.
 *
 * C99, no malloc, no recursion, no global mutable state: all scratch memory lives in the
 * caller's work struct.  Every entry point returns a status (bit flags, 0 = ok) and never
 * writes NaN or inf into its outputs.
 */
#include <math.h>
#include <stddef.h>
#include <stdint.h>

/* CasADi's work vectors, where the generated code declares any */
#if MAC_HAS_CW
#define MAC_CW(w) ((w)->cw)
#else
#define MAC_CW(w) ((mac_real *)0)
#endif
#if MAC_HAS_CIW
#define MAC_CIW(w) ((w)->ciw)
#else
#define MAC_CIW(w) ((int *)0)
#endif

/* 1 when every x[i] is finite.  Read from the bit pattern (exponent all ones = NaN or
 * inf), not from x - x == 0 or isfinite: -ffast-math / -Ofast let the compiler assume that
 * no NaN exists and fold those tests to true.  The exponent bits plus one in the lowest
 * exponent bit carry into the sign bit exactly when they are all ones, so an OR of the sums
 * has its sign bit set when any value is not finite: three integer operations a value, no
 * compare and no early exit, so that the loop vectorizes (SSE2 has no 64-bit compare). */
static int mac_finite(const mac_real *x, int n) {
  int i;
#if MAC_REAL_IS_FLOAT
  uint32_t bad = 0;
  for (i = 0; i < n; ++i) {
    union { float f; uint32_t u; } v;
    v.f = x[i];
    bad |= (v.u & 0x7f800000u) + 0x00800000u;
  }
  return !(bad >> 31);
#else
  uint64_t bad = 0;
  for (i = 0; i < n; ++i) {
    union { double f; uint64_t u; } v;
    v.f = x[i];
    bad |= (v.u & 0x7ff0000000000000u) + 0x0010000000000000u;
  }
  return !(bad >> 63);
#endif
}
