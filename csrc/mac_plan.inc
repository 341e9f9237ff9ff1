/* mac reference generator: the planned move of simulate.plan (mac/planning.py) in C.
 *
 * Included once by the generated <name>_plan.c (codegen.planner) after its MAC_PLAN_* macros
 * and constant tables.  A move from y0 through n_via via points to the goal, at rest at both
 * ends, in the normalized time u = (t - t0) / T in [0, 1] (001, eq. 35-38):
 *
 *  - the coordinates: the outputs as they are, except (orientation SHORTEST) every ZYX frame's
 *    three angles, replaced by the rotation vector phi of R0' R (R0 the start orientation;
 *    eq. 38: one fixed axis without via points), and every planar yaw, moved by the wrapped
 *    difference of each leg;
 *  - their path: the piecewise polynomial of degree D = 2 RS + 1 through the points at the
 *    knots u_i with derivatives 1..RS zero at both ends and 0..2 RS continuous at every via
 *    point (the interpolating B-spline of scipy's make_interp_spline that mac.planning uses,
 *    written per segment in Hermite form: the RS derivatives at each via point are the
 *    unknowns of one linear system, the continuity of derivatives RS + 1..2 RS its equations);
 *    without via points the rest-to-rest polynomial of eq. 36 (the quintic for RS = 2);
 *  - the output: the coordinates, and for a ZYX frame zyx(R0 exp([phi(u)])) and its
 *    u-derivatives (the same CasADi expression mac.planning differentiates, generated as
 *    MAC_PLAN_ZYX), unwrapped to the turn of the same spline through the raw angles.
 *
 * C99, no malloc, no recursion, no global mutable state: the plan lives in the caller's
 * struct.  Every entry point returns status bits (0 = ok) and never writes NaN or inf.
 */
#include <math.h>
#include <stddef.h>
#include <stdint.h>

#if MAC_PLAN_REAL_IS_FLOAT
#define MAC_PLAN_SQRT sqrtf
#define MAC_PLAN_ATAN2 atan2f
#define MAC_PLAN_SIN sinf
#define MAC_PLAN_COS cosf
#define MAC_PLAN_FABS fabsf
#define MAC_PLAN_FMOD fmodf
#define MAC_PLAN_RINT nearbyintf
#define MAC_PLAN_POW powf
#else
#define MAC_PLAN_SQRT sqrt
#define MAC_PLAN_ATAN2 atan2
#define MAC_PLAN_SIN sin
#define MAC_PLAN_COS cos
#define MAC_PLAN_FABS fabs
#define MAC_PLAN_FMOD fmod
#define MAC_PLAN_RINT nearbyint
#define MAC_PLAN_POW pow
#endif

#define MAC_PLAN_PI ((mac_real)3.141592653589793238462)
#define MAC_PLAN_TWO_PI ((mac_real)6.283185307179586476925)
/* the columns of the path: the NY coordinates, then (SHORTEST) every frame's raw angles */
#define MAC_PLAN_NCOL (MAC_PLAN_NY + 3 * MAC_PLAN_NROT)
#define MAC_PLAN_NC (MAC_PLAN_D + 1) /* coefficients of one segment's polynomial */

/* 1 when every x[i] is finite, from the bit pattern (it survives -ffast-math) */
static int mac_plan_finite(const mac_real *x, int n) {
  int i, ok = 1;
  for (i = 0; i < n; ++i) {
#if MAC_PLAN_REAL_IS_FLOAT
    union { float f; uint32_t u; } v;
    v.f = x[i];
    ok &= (v.u & 0x7f800000u) != 0x7f800000u;
#else
    union { double f; uint64_t u; } v;
    v.f = x[i];
    ok &= (v.u & 0x7ff0000000000000u) != 0x7ff0000000000000u;
#endif
  }
  return ok;
}

#if MAC_PLAN_NROT
/* R = Rz(yaw) Ry(pitch) Rx(roll), row-major (the outputs' ZYX angles, mac.model.euler_zyx's
 * inverse) */
static void mac_plan_zyx_matrix(const mac_real *e, mac_real *R) {
  mac_real cy = MAC_PLAN_COS(e[0]), sy = MAC_PLAN_SIN(e[0]), cp = MAC_PLAN_COS(e[1]), sp = MAC_PLAN_SIN(e[1]);
  mac_real cr = MAC_PLAN_COS(e[2]), sr = MAC_PLAN_SIN(e[2]);
  R[0] = cy * cp; R[1] = cy * sp * sr - sy * cr; R[2] = cy * sp * cr + sy * sr;
  R[3] = sy * cp; R[4] = sy * sp * sr + cy * cr; R[5] = sy * sp * cr - cy * sr;
  R[6] = -sp;     R[7] = cp * sr;                R[8] = cp * cr;
}

/* phi: the rotation vector of R0' R (|phi| <= pi; R0 column-major, R row-major), by the unit
 * quaternion of the relative rotation (the largest of its four components first, for
 * accuracy at any angle), w >= 0 */
static void mac_plan_rotvec(const mac_real *R0, const mac_real *R, mac_real *phi) {
  mac_real M[9], q[4], n, angle, scale;
  int i, j, k;
  for (i = 0; i < 3; ++i)
    for (j = 0; j < 3; ++j) {
      M[3 * i + j] = 0;
      for (k = 0; k < 3; ++k) M[3 * i + j] += R0[3 * i + k] * R[3 * k + j];
    }
  {
    mac_real tr = M[0] + M[4] + M[8];
    if (tr >= M[0] && tr >= M[4] && tr >= M[8]) {
      q[3] = 1 + tr; q[0] = M[7] - M[5]; q[1] = M[2] - M[6]; q[2] = M[3] - M[1];
    } else if (M[0] >= M[4] && M[0] >= M[8]) {
      q[0] = 1 + M[0] - M[4] - M[8]; q[1] = M[1] + M[3]; q[2] = M[2] + M[6]; q[3] = M[7] - M[5];
    } else if (M[4] >= M[8]) {
      q[0] = M[1] + M[3]; q[1] = 1 + M[4] - M[0] - M[8]; q[2] = M[5] + M[7]; q[3] = M[2] - M[6];
    } else {
      q[0] = M[2] + M[6]; q[1] = M[5] + M[7]; q[2] = 1 + M[8] - M[0] - M[4]; q[3] = M[3] - M[1];
    }
  }
  n = MAC_PLAN_SQRT(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (q[3] < 0) n = -n;
  for (i = 0; i < 4; ++i) q[i] /= n;
  n = MAC_PLAN_SQRT(q[0] * q[0] + q[1] * q[1] + q[2] * q[2]);
  angle = 2 * MAC_PLAN_ATAN2(n, q[3]);
  /* angle / sin(angle / 2), its series near 0 */
  scale = angle <= (mac_real)1e-3 ? 2 + angle * angle / 12 + 7 * angle * angle * angle * angle / 2880
                                  : angle / MAC_PLAN_SIN(angle / 2);
  for (i = 0; i < 3; ++i) phi[i] = scale * q[i];
}
#endif

/* the path's u-derivatives 0..MAC_PLAN_K of every column at u in [0, 1]: jet[col][k] */
static void mac_plan_path(const MAC_PLAN_T *p, mac_real u, mac_real jet[MAC_PLAN_NCOL][MAC_PLAN_K + 1]) {
  int seg = 0, col, k, j;
  mac_real h, s, inv_h;
  while (seg + 1 < p->nseg && u >= p->knot[seg + 1]) ++seg;
  h = p->knot[seg + 1] - p->knot[seg];
  s = (u - p->knot[seg]) / h;
  inv_h = 1 / h;
  for (col = 0; col < MAC_PLAN_NCOL; ++col) {
    const mac_real *c = p->coef + (seg * MAC_PLAN_NCOL + col) * MAC_PLAN_NC;
    mac_real f = 1; /* 1 / h^k */
    for (k = 0; k <= MAC_PLAN_K; ++k) {
      /* d^k/ds^k of sum c_j s^j by Horner, then over h^k: the u-derivative */
      mac_real acc = 0;
      for (j = MAC_PLAN_D; j >= k; --j) acc = acc * s + c[j] * mac_plan_falling[j * MAC_PLAN_NC + k];
      jet[col][k] = acc * f;
      f *= inv_h;
    }
  }
#if MAC_PLAN_NROT
  if (p->shortest) {
    int g, r;
    for (g = 0; g < MAC_PLAN_NROT; ++g) {
      /* the frame's angles from its rotation vector's jet (CasADi's arrays are column-major) */
      mac_real in[3 * (MAC_PLAN_K + 1)], out[3 * (MAC_PLAN_K + 1)];
      const mac_real *arg[MAC_PLAN_ZYX_SZ_ARG];
      mac_real *res[MAC_PLAN_ZYX_SZ_RES];
      int iw[MAC_PLAN_ZYX_SZ_IW + 1];
      mac_real w[MAC_PLAN_ZYX_SZ_W + 1];
      for (r = 0; r < 3; ++r)
        for (k = 0; k <= MAC_PLAN_K; ++k) in[3 * k + r] = jet[mac_plan_rot[3 * g + r]][k];
      arg[0] = p->R0 + 9 * g;
      arg[1] = in;
      res[0] = out;
      MAC_PLAN_ZYX(arg, res, iw, w, 0);
      for (r = 0; r < 3; ++r) {
        mac_real raw = jet[MAC_PLAN_NY + 3 * g + r][0];
        out[r] += MAC_PLAN_TWO_PI * MAC_PLAN_RINT((raw - out[r]) / MAC_PLAN_TWO_PI);
        for (k = 0; k <= MAC_PLAN_K; ++k) jet[mac_plan_rot[3 * g + r]][k] = out[3 * k + r];
      }
    }
  }
#endif
}

/* Solve A X = B in place by LU with partial pivoting (A n x n row-major, B n x m): 0, or 1
 * where a pivot is zero (the knots' system is nonsingular for increasing knots) */
static int mac_plan_solve(mac_real *A, mac_real *B, int *piv, int n, int m) {
  int i, j, k;
  for (k = 0; k < n; ++k) {
    int best = k;
    for (i = k + 1; i < n; ++i)
      if (MAC_PLAN_FABS(A[i * n + k]) > MAC_PLAN_FABS(A[best * n + k])) best = i;
    piv[k] = best;
    if (A[best * n + k] == 0) return 1;
    if (best != k) {
      for (j = 0; j < n; ++j) { mac_real a = A[k * n + j]; A[k * n + j] = A[best * n + j]; A[best * n + j] = a; }
      for (j = 0; j < m; ++j) { mac_real b = B[k * m + j]; B[k * m + j] = B[best * m + j]; B[best * m + j] = b; }
    }
    for (i = k + 1; i < n; ++i) {
      mac_real l = A[i * n + k] / A[k * n + k];
      if (l == 0) continue;
      for (j = k + 1; j < n; ++j) A[i * n + j] -= l * A[k * n + j];
      for (j = 0; j < m; ++j) B[i * m + j] -= l * B[k * m + j];
    }
  }
  for (k = n - 1; k >= 0; --k)
    for (j = 0; j < m; ++j) {
      mac_real acc = B[k * m + j];
      for (i = k + 1; i < n; ++i) acc -= A[k * n + i] * B[i * m + j];
      B[k * m + j] = acc / A[k * n + k];
    }
  return 0;
}

/* h^e for a small integer e of either sign */
static mac_real mac_plan_ipow(mac_real h, int e) {
  mac_real r = 1, b = e < 0 ? 1 / h : h;
  int n = e < 0 ? -e : e;
  while (n-- > 0) r *= b;
  return r;
}

size_t MAC_PLAN_FN(plan_size)(void) { return sizeof(MAC_PLAN_T); }

int MAC_PLAN_FN(plan)(MAC_PLAN_T *p, const mac_real *y0, const mac_real *via, int n_via, const mac_real *goal,
                      const mac_real *fractions, int orientation, mac_real t0, mac_real duration) {
  int i, col, k, m, npts, nu;
  mac_real tt[2];
  if (p == NULL) return MAC_PLAN_BAD_ARGUMENT;
  p->valid = 0;
  if (y0 == NULL || goal == NULL || n_via < 0 || n_via > MAC_PLAN_MAX_VIA || (n_via > 0 && via == NULL) ||
      (orientation != MAC_PLAN_EULER && orientation != MAC_PLAN_SHORTEST))
    return MAC_PLAN_BAD_ARGUMENT;
  tt[0] = t0;
  tt[1] = duration;
  if (!mac_plan_finite(y0, MAC_PLAN_NY) || !mac_plan_finite(goal, MAC_PLAN_NY) ||
      (n_via > 0 && !mac_plan_finite(via, n_via * MAC_PLAN_NY)) ||
      (n_via > 0 && fractions != NULL && !mac_plan_finite(fractions, n_via)) || !mac_plan_finite(tt, 2))
    return MAC_PLAN_NONFINITE_INPUT;
  if (!(duration > 0)) return MAC_PLAN_BAD_ARGUMENT;
  npts = n_via + 2;
  /* the knots: equal fractions i / (n + 1) (numpy's linspace), or the given ones, increasing in (0, 1) */
  p->knot[0] = 0;
  for (i = 1; i <= n_via; ++i) {
    p->knot[i] = fractions != NULL ? fractions[i - 1] : (mac_real)i * ((mac_real)1 / (mac_real)(n_via + 1));
    if (!(p->knot[i] > p->knot[i - 1] && p->knot[i] < 1)) return MAC_PLAN_BAD_ARGUMENT;
  }
  p->knot[npts - 1] = 1;
  p->nseg = npts - 1;
  p->shortest = orientation == MAC_PLAN_SHORTEST;
  /* the points' coordinates, val[point][col] */
  for (i = 0; i < npts; ++i) {
    const mac_real *y = i == 0 ? y0 : i == npts - 1 ? goal : via + (i - 1) * MAC_PLAN_NY;
    mac_real *v = p->val + i * MAC_PLAN_NCOL;
    for (col = 0; col < MAC_PLAN_NY; ++col) v[col] = y[col];
    for (col = MAC_PLAN_NY; col < MAC_PLAN_NCOL; ++col) v[col] = 0;
#if MAC_PLAN_NROT
    if (p->shortest) {
      int g, r;
      for (g = 0; g < MAC_PLAN_NROT; ++g) {
        mac_real e[3], R[9], phi[3];
        int c;
        for (r = 0; r < 3; ++r) e[r] = y[mac_plan_rot[3 * g + r]];
        mac_plan_zyx_matrix(e, R);
        if (i == 0) /* R0, column-major as the CasADi function reads it */
          for (r = 0; r < 3; ++r)
            for (c = 0; c < 3; ++c) p->R0[9 * g + 3 * c + r] = R[3 * r + c];
        mac_plan_rotvec(p->R0 + 9 * g, R, phi);
        for (r = 0; r < 3; ++r) {
          v[mac_plan_rot[3 * g + r]] = phi[r];
          v[MAC_PLAN_NY + 3 * g + r] = e[r];
        }
      }
    }
#endif
#if MAC_PLAN_NYAW
    if (p->shortest && i > 0) {
      int j;
      for (j = 0; j < MAC_PLAN_NYAW; ++j) { /* each leg by the wrapped difference, floored as Python's % */
        int c = mac_plan_yaw[j];
        mac_real prev = p->val[(i - 1) * MAC_PLAN_NCOL + c];
        mac_real d = MAC_PLAN_FMOD(y[c] - prev + MAC_PLAN_PI, MAC_PLAN_TWO_PI);
        if (d < 0) d += MAC_PLAN_TWO_PI;
        v[c] = prev + d - MAC_PLAN_PI;
      }
    }
#endif
  }
  /* derivatives 1..RS at every point: zero at the ends, the linear system's solution at the
   * via points (unknown (i - 1) RS + m - 1 of via point i; equation (i - 1) RS + k - RS - 1:
   * the k-th derivative, k = RS + 1 .. 2 RS, equal from both sides of via point i) */
  for (i = 0; i < npts * MAC_PLAN_RS * MAC_PLAN_NCOL; ++i) p->der[i] = 0;
  nu = n_via * MAC_PLAN_RS;
  if (n_via > 0) {
    for (i = 0; i < nu * nu; ++i) p->lu[i] = 0;
    for (i = 1; i <= n_via; ++i) {
      mac_real hl = p->knot[i] - p->knot[i - 1], hr = p->knot[i + 1] - p->knot[i];
      for (k = MAC_PLAN_RS + 1; k <= 2 * MAC_PLAN_RS; ++k) {
        int row = (i - 1) * MAC_PLAN_RS + k - MAC_PLAN_RS - 1;
        const mac_real *e1 = mac_plan_e1 + (k - MAC_PLAN_RS - 1) * 2 * (MAC_PLAN_RS + 1);
        const mac_real *e0 = mac_plan_e0 + (k - MAC_PLAN_RS - 1) * 2 * (MAC_PLAN_RS + 1);
        mac_real *a = p->lu + row * nu, *b = p->rhs + row * MAC_PLAN_NCOL;
        mac_real sl = mac_plan_ipow(hl, -k), sr = mac_plan_ipow(hr, -k);
        for (m = 1; m <= MAC_PLAN_RS; ++m) {
          mac_real fl = mac_plan_ipow(hl, m - k), fr = mac_plan_ipow(hr, m - k);
          if (i > 1) a[(i - 2) * MAC_PLAN_RS + m - 1] += e1[m] * fl;
          a[(i - 1) * MAC_PLAN_RS + m - 1] += e1[MAC_PLAN_RS + 1 + m] * fl - e0[m] * fr;
          if (i < n_via) a[i * MAC_PLAN_RS + m - 1] -= e0[MAC_PLAN_RS + 1 + m] * fr;
        }
        for (col = 0; col < MAC_PLAN_NCOL; ++col) {
          mac_real yl = p->val[(i - 1) * MAC_PLAN_NCOL + col], yi = p->val[i * MAC_PLAN_NCOL + col];
          mac_real yr = p->val[(i + 1) * MAC_PLAN_NCOL + col];
          b[col] = -(e1[0] * yl + e1[MAC_PLAN_RS + 1] * yi) * sl + (e0[0] * yi + e0[MAC_PLAN_RS + 1] * yr) * sr;
        }
      }
    }
    if (mac_plan_solve(p->lu, p->rhs, p->piv, nu, MAC_PLAN_NCOL) != 0) return MAC_PLAN_NONFINITE_INTERNAL;
    for (i = 1; i <= n_via; ++i)
      for (m = 1; m <= MAC_PLAN_RS; ++m)
        for (col = 0; col < MAC_PLAN_NCOL; ++col)
          p->der[(i * MAC_PLAN_RS + m - 1) * MAC_PLAN_NCOL + col] = p->rhs[((i - 1) * MAC_PLAN_RS + m - 1) * MAC_PLAN_NCOL + col];
  }
  /* every segment's polynomial in s = (u - u_i) / h from its ends' scaled derivatives
   * y^(m) h^m (the Hermite map of degree D) */
  for (i = 0; i < p->nseg; ++i) {
    mac_real h = p->knot[i + 1] - p->knot[i];
    for (col = 0; col < MAC_PLAN_NCOL; ++col) {
      mac_real data[2 * (MAC_PLAN_RS + 1)], hm = 1;
      mac_real *c = p->coef + (i * MAC_PLAN_NCOL + col) * MAC_PLAN_NC;
      int j;
      data[0] = p->val[i * MAC_PLAN_NCOL + col];
      data[MAC_PLAN_RS + 1] = p->val[(i + 1) * MAC_PLAN_NCOL + col];
      for (m = 1; m <= MAC_PLAN_RS; ++m) {
        hm *= h;
        data[m] = p->der[(i * MAC_PLAN_RS + m - 1) * MAC_PLAN_NCOL + col] * hm;
        data[MAC_PLAN_RS + 1 + m] = p->der[((i + 1) * MAC_PLAN_RS + m - 1) * MAC_PLAN_NCOL + col] * hm;
      }
      for (j = 0; j < MAC_PLAN_NC; ++j) {
        mac_real acc = 0;
        for (m = 0; m < 2 * (MAC_PLAN_RS + 1); ++m) acc += mac_plan_herm[j * 2 * (MAC_PLAN_RS + 1) + m] * data[m];
        c[j] = acc;
      }
    }
  }
  if (!mac_plan_finite(p->coef, p->nseg * MAC_PLAN_NCOL * MAC_PLAN_NC)) return MAC_PLAN_NONFINITE_INTERNAL;
  p->t0 = t0;
  p->T = duration;
  p->valid = 1;
  return 0;
}

int MAC_PLAN_FN(plan_retime)(MAC_PLAN_T *p, mac_real t0, mac_real duration) {
  mac_real tt[2];
  if (p == NULL || !p->valid) return MAC_PLAN_BAD_ARGUMENT;
  tt[0] = t0;
  tt[1] = duration;
  if (!mac_plan_finite(tt, 2)) return MAC_PLAN_NONFINITE_INPUT;
  if (!(duration > 0)) return MAC_PLAN_BAD_ARGUMENT;
  p->t0 = t0;
  p->T = duration;
  return 0;
}

int MAC_PLAN_FN(ref)(const MAC_PLAN_T *p, mac_real t, mac_real *ref) {
  mac_real jet[MAC_PLAN_NCOL][MAC_PLAN_K + 1], out[MAC_PLAN_NY * (MAC_PLAN_R + 1)], u, scale;
  int i, k, moving;
  if (p == NULL || ref == NULL || !p->valid) return MAC_PLAN_BAD_ARGUMENT;
  if (!mac_plan_finite(&t, 1)) return MAC_PLAN_NONFINITE_INPUT;
  u = (t - p->t0) / p->T;
  u = u < 0 ? 0 : u > 1 ? 1 : u;
  mac_plan_path(p, u, jet);
  moving = p->t0 < t && t < p->t0 + p->T; /* at rest before and after the move */
  for (i = 0; i < MAC_PLAN_NY; ++i) {
    scale = 1;
    for (k = 0; k <= MAC_PLAN_R; ++k) {
      out[i * (MAC_PLAN_R + 1) + k] = k == 0 ? jet[i][0] : moving ? jet[i][k] * scale : 0;
      scale /= p->T;
    }
  }
  if (!mac_plan_finite(out, MAC_PLAN_NY * (MAC_PLAN_R + 1))) return MAC_PLAN_NONFINITE_INTERNAL;
  for (i = 0; i < MAC_PLAN_NY * (MAC_PLAN_R + 1); ++i) ref[i] = out[i];
  return 0;
}

int MAC_PLAN_FN(plan_duration)(const MAC_PLAN_T *p, const mac_real *velocity, const mac_real *acceleration,
                               const mac_real *jerk, mac_real *duration) {
  const mac_real *lim[3];
  mac_real peak[3][MAC_PLAN_NY], T = 0;
  int i, k;
  if (p == NULL || duration == NULL || !p->valid) return MAC_PLAN_BAD_ARGUMENT;
  lim[0] = velocity;
  lim[1] = acceleration;
  lim[2] = jerk;
  for (k = 0; k < 3; ++k) {
    if (lim[k] == NULL) continue;
    for (i = 0; i < MAC_PLAN_NY; ++i) {
      mac_real l = lim[k][i];
      if (l != l) return MAC_PLAN_NONFINITE_INPUT; /* (inf is no limit on that output) */
      if (!(l > 0)) return MAC_PLAN_BAD_ARGUMENT;
    }
  }
  /* the peaks of |y'|, |y''|, |y'''| at T = 1 (mac.planning.PlannedMove.peaks): a straight
   * leg's exactly (the rest-to-rest polynomial's extrema times the distance), else over
   * MAC_PLAN_PEAK_SAMPLES equally spaced u */
  if (p->nseg == 1 && !(MAC_PLAN_NROT && p->shortest)) {
    for (i = 0; i < MAC_PLAN_NY; ++i) {
      mac_real d = MAC_PLAN_FABS(p->val[MAC_PLAN_NCOL + i] - p->val[i]);
      for (k = 0; k < 3; ++k) peak[k][i] = mac_plan_peak[k] * d;
    }
  } else {
    int j;
    mac_real jet[MAC_PLAN_NCOL][MAC_PLAN_K + 1];
    for (k = 0; k < 3; ++k)
      for (i = 0; i < MAC_PLAN_NY; ++i) peak[k][i] = 0;
    for (j = 0; j < MAC_PLAN_PEAK_SAMPLES; ++j) {
      mac_real u = j == MAC_PLAN_PEAK_SAMPLES - 1 ? 1 : (mac_real)j * ((mac_real)1 / (MAC_PLAN_PEAK_SAMPLES - 1));
      mac_plan_path(p, u, jet);
      for (k = 0; k < 3; ++k)
        for (i = 0; i < MAC_PLAN_NY; ++i) {
          mac_real a = MAC_PLAN_FABS(jet[i][k + 1]);
          if (a > peak[k][i]) peak[k][i] = a;
        }
    }
  }
  for (k = 0; k < 3; ++k) {
    if (lim[k] == NULL) continue;
    for (i = 0; i < MAC_PLAN_NY; ++i) {
      mac_real x = peak[k][i] / lim[k][i];
      x = k == 0 ? x : k == 1 ? MAC_PLAN_SQRT(x) : MAC_PLAN_POW(x, (mac_real)1 / 3);
      if (x > T) T = x;
    }
  }
  if (!mac_plan_finite(&T, 1)) return MAC_PLAN_NONFINITE_INTERNAL;
  *duration = T;
  return 0;
}
